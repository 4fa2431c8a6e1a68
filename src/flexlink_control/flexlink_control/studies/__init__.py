"""Studies over many runs: dispatch on dask, lockstep jobs, sweeps, Monte Carlo, rest-to-
rest, the report and its metrics."""
