"""The paper's state space counted exactly, with no learner: its sizes (eqs. (8)–(11))
and the aliasing of its observations."""
