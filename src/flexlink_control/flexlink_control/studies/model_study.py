"""The seed's inverse-dynamics experiments (§5.2.5.1, §5.3.4.1) on the pure model core
(pure: no ROS). ``scripts/model_study.py`` is the command line that runs :data:`CASES`, writes
the metrics and plots; its docstring says what the study shows.

Each case runs with full-state feedback, the control sampled at 1 kHz and held over each
RK4 step, and the 0.3 cos t joint disturbance where the seed uses it. A physical run
whose link-tip slope exceeds :data:`flexlink_sim.model.validity.LOST_TIP_SLOPE` (0.5 rad, far
outside the model) is stopped and reported as diverged; a run that only leaves the
validity bound (:class:`flexlink_sim.model.validity.ValidityBound`) runs on and says when it
left (``left_model_at_s``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flexlink_control.laws.inverse_dynamics import InverseDynamicsGains, inverse_dynamics_torque
from flexlink_sim.model.dynamics import ArmModel, dynamics
from flexlink_sim.model.integrators import rk4_step
from flexlink_sim.model.validity import LOST_TIP_SLOPE, ValidityBound, deflection_figures, outside

__all__ = ["CASES", "DT", "THETA_D", "RunResult", "StudyCase", "metrics", "reference", "run", "tip_slopes"]


@dataclass(frozen=True)
class StudyCase:
    name: str
    preset: str
    kp: tuple[float, float]
    kd: tuple[float, float]
    disturbance: float  # amplitude a of d_i(t) = a cos t on every joint [N·m]
    seed_ref: str
    ramp: float = 0.0  # > 0: reach θ_d along a quintic in this time [s]; 0: step, as the seed


CASES = [
    StudyCase("book_5_2_5_1", "book", (0.2, 0.2), (0.1, 0.1), 0.0, "§5.2.5.1, Fig. 5.3"),
    StudyCase("book_5_2_5_1_disturbed", "book", (0.2, 0.2), (0.1, 0.1), 0.3, "§5.2.5.1, Fig. 5.4"),
    StudyCase("book_5_3_4_1_disturbed", "book", (10.5, 15.5), (10.9, 15.0), 0.3, "§5.3.4.1, Fig. 5.7"),
    StudyCase("deluca_step", "deluca", (10.5, 15.5), (10.9, 15.0), 0.0, "§5.3.4.1 gains, step"),
    StudyCase("deluca_ramp", "deluca", (10.5, 15.5), (10.9, 15.0), 0.0, "§5.3.4.1 gains, 10 s quintic", 10.0),
    StudyCase(
        "deluca_ramp_disturbed",
        "deluca",
        (10.5, 15.5),
        (10.9, 15.0),
        0.3,
        "§5.3.4.1 gains, 10 s quintic",
        10.0,
    ),
]
THETA_D = np.array([1.0, 1.4])
DT = 1e-3


def tip_slopes(model: ArmModel, q: np.ndarray) -> np.ndarray:
    """|w′_i(L_i)| per link (:func:`flexlink_sim.model.validity.deflection_figures`)."""
    return deflection_figures(model.kinematics, q)[0]


def left_model_at(model: ArmModel, t: np.ndarray, q: np.ndarray) -> float | None:
    """The first time [s] the states q ``(T, N)`` leave the default validity bound."""
    if not model.params.physical:
        return None
    left = np.flatnonzero(outside(ValidityBound(), *deflection_figures(model.kinematics, q)))
    return float(t[left[0]]) if left.size else None


def reference(exp: StudyCase, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """θ_d, θ̇_d, θ̈_d: a step to THETA_D, or a rest-to-rest quintic over ``exp.ramp``."""
    if exp.ramp <= 0.0 or t >= exp.ramp:
        return THETA_D, np.zeros(2), np.zeros(2)
    s = t / exp.ramp
    pos = 10 * s**3 - 15 * s**4 + 6 * s**5
    vel = (30 * s**2 - 60 * s**3 + 30 * s**4) / exp.ramp
    acc = (60 * s - 180 * s**2 + 120 * s**3) / exp.ramp**2
    return THETA_D * pos, THETA_D * vel, THETA_D * acc


@dataclass(frozen=True)
class RunResult:
    """One run: times (K,) [s], states (K, 2N), torques (K, n) [N·m]; ``diverged`` if it
    was stopped for leaving the model's range (then it ends there)."""

    t: np.ndarray
    x: np.ndarray
    tau: np.ndarray
    diverged: bool


def run(exp: StudyCase, model: ArmModel, duration: float) -> RunResult:
    gains = InverseDynamicsGains(np.array(exp.kp), np.array(exp.kd))
    n_steps = round(duration / DT)
    x = np.zeros(model.index.size)
    physical = model.params.physical
    t = DT * np.arange(n_steps + 1)
    xs = np.empty((n_steps + 1, x.size))
    taus = np.empty((n_steps + 1, 2))
    xs[0] = x
    for k in range(n_steps + 1):
        q, qd = x[model.index.q], x[model.index.qd]
        tau = inverse_dynamics_torque(model, q, qd, *reference(exp, t[k]), gains)
        taus[k] = tau
        if k == n_steps:
            break
        if not np.all(np.isfinite(x)) or (physical and tip_slopes(model, q).max() > LOST_TIP_SLOPE):
            return RunResult(t[: k + 1], xs[: k + 1], taus[: k + 1], diverged=True)
        applied = tau + exp.disturbance * np.cos(t[k])
        x = rk4_step(dynamics, t[k], x, DT, applied, model)
        xs[k + 1] = x
    return RunResult(t, xs, taus, diverged=False)


def metrics(exp: StudyCase, model: ArmModel, result: RunResult) -> dict[str, object]:
    t, xs, tau = result.t, result.x, result.tau
    if result.diverged:
        return {
            "experiment": exp.name,
            "seed": exp.seed_ref,
            "preset": exp.preset,
            "disturbance_Nm": exp.disturbance,
            "diverged_at_s": float(t[-1]),
            "max_abs_tip_slope_rad": float(tip_slopes(model, xs[-1, model.index.q]).max()),
            "peak_torque_Nm": [float(np.abs(tau[:, j]).max()) for j in range(2)],
        }
    theta, v = xs[:, model.index.theta], xs[:, model.index.v]
    err = theta - THETA_D
    last = t >= t[-1] - 5.0
    band = 0.02 * np.abs(THETA_D)
    settled = []
    for j in range(2):
        outside = np.nonzero(np.abs(err[:, j]) > band[j])[0]
        settled.append(
            float(t[outside[-1] + 1]) if outside.size and outside[-1] + 1 < t.size else float("nan")
        )
    return {
        "experiment": exp.name,
        "seed": exp.seed_ref,
        "preset": exp.preset,
        "disturbance_Nm": exp.disturbance,
        "settling_time_2pct_s": settled,
        "final_joint_error_rad": [float(e) for e in err[-1]],
        "rms_joint_error_last5s_rad": [float(np.sqrt(np.mean(err[last, j] ** 2))) for j in range(2)],
        "rms_vibration_last5s": float(np.sqrt(np.mean(np.sum(v[last] ** 2, axis=1)))),
        "max_abs_tip_slope_rad": float(tip_slopes(model, xs[:, model.index.q]).max()),
        "left_model_at_s": left_model_at(model, t, xs[:, model.index.q]),
        "peak_torque_Nm": [float(np.abs(tau[:, j]).max()) for j in range(2)],
        "diverged_at_s": None,
    }
