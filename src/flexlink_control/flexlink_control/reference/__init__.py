"""What a law follows: trajectories of waypoints and the input shapers (pure)."""
