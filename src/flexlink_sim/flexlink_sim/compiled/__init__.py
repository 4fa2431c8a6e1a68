"""Compiled kernels of the model (numba, cache=True): one arm's dynamics and RK4 step, and
a batch of arms; the numpy model is their reference."""
