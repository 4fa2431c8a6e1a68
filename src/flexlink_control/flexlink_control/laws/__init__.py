"""Control laws (pure): the law protocol, the plugin API, the built-in laws and baselines,
their compiled kernels."""
