"""Live viser dashboard of the co-simulated arm."""
