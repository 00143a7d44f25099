"""Closed-loop evaluation (paper Sec. 5): Go offline metrics, the arena and Elo; robot rollouts."""
