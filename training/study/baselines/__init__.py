"""What the learner is compared with: the comparison table, and the speeds that open-loop
head gaits reach at each N."""
