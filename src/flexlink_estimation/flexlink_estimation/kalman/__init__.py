"""The Kalman filter of the arm's full state (pure), its settings and its compiled kernels."""
