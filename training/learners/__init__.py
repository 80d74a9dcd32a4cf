"""One home for learners: the paper's, and the baselines it is compared with.

Every learner is one module here behind :class:`training.learners.base.Learner` (fit on
the config's task, act, a greedy rollout, save and load) and one row of :data:`LEARNERS`.
A learner is imported only when it is built, so a learner whose optional extra is
missing costs nothing until it is asked for, and then is one line naming the extra.
"""
