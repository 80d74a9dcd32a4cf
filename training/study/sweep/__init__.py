"""The N x p learning sweep: its cells, budget and cost, the aliasing the cells visit,
and the tables read from its results."""
