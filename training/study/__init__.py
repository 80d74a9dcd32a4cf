"""The studies built on the learner: sweep/, markov/, transfer/ and baselines/, and the
categorical axes (axes.py) that the sweep and the transfer table share."""
