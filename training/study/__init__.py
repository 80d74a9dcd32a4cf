"""The studies built on the learner: sweeps, Markov checks, transfer, baselines."""
