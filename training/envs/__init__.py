"""Gymnasium environments over the learner's task (registered by ``import snake_bullet``)."""
