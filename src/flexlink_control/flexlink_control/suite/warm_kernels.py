"""Fill the compiled-kernel cache once, for every preset (``scripts/setup_env.sh`` runs it).

    .venv/bin/python -m flexlink_control.suite.warm_kernels

numba compiles a kernel on first use and keeps the machine code in ``__pycache__``
beside its module (``cache=True``). On an empty cache the first node to start would
compile them: ~4 s for the dynamics, ~8 s for the filter's on this machine. Run once after
installing, every node then starts on a warm cache (~0.4 s of kernels). Idempotent.
"""

from __future__ import annotations

import sys
import time
import warnings

import numpy as np

from flexlink_control.laws.inverse_dynamics import InverseDynamicsGains, inverse_dynamics_torque
from flexlink_control.laws.sliding_mode import SlidingModeGains, sliding_mode_torque
from flexlink_estimation.kalman.filter import ArmKalmanFilter, FilterConfig
from flexlink_sim.compiled.dynamics import attach
from flexlink_sim.model.dynamics import NonPhysicalModelWarning, build_model
from flexlink_sim.model.params import PRESETS, load_preset
from flexlink_sim.simulation.population import ArmPopulation

__all__ = ["main", "warm"]


def warm() -> float:
    """Compile (or load) every kernel for every preset; returns the seconds it took."""
    start = time.monotonic()
    for preset in PRESETS:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NonPhysicalModelWarning)
            model = build_model(load_preset(preset))
        attach(model)
        ArmPopulation(model, 2)  # the batched kernel (one compilation serves every preset)
        n, N = model.n_links, model.n_coordinates
        for discretisation in ("tustin", "zoh"):
            ArmKalmanFilter(
                model, FilterConfig(dt=1e-3, discretisation=discretisation, disturbance_states=True)
            )
        q, qd, ref = np.zeros(N), np.zeros(N), np.zeros(n)
        ones = np.ones(n)
        inverse_dynamics_torque(model, q, qd, ref, ref, ref, InverseDynamicsGains(ones, ones))
        for boundary in ("sign", "sat", "tanh"):
            gains = SlidingModeGains(ones, ones, ones, boundary, 0.05)
            sliding_mode_torque(model, q, qd, ref, ref, ref, gains)
    return time.monotonic() - start


def main() -> int:
    print(f"warm_kernels: every kernel compiled or loaded in {warm():.1f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
