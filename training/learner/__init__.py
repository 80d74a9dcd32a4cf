"""The paper's learner: config, task rules, encoder, Q-tables, policy, trainer, kernel."""
