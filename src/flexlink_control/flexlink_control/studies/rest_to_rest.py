"""The rest-to-rest study on the pure core (no ROS): one move, every controller that applies,
unshaped and behind each input shaper; ``scripts/rest_to_rest.py`` is its command line.

Each run starts at rest at θ = 0, follows the quintic rest-to-rest move to the target in
``T`` seconds (:func:`flexlink_control.reference.trajectory.quintic_rest_to_rest`), shaped or not
(:mod:`flexlink_control.reference.shaping`, designed from the arm's first locked-joint mode at the
target), with the controller's gains of the shipped experiment (``experiments/<preset>_<law>``)
on the true state at 1 kHz (the torque held over each RK4 step, as the simulator does).

Metrics per run: move time (when the shaped reference ends), residual vibration (the
tip's deflection from where the rigid arm's tip would be, RMS and peak over the
``RESIDUAL_WINDOW_S`` after the reference ends), peak and RMS torque, overshoot of each
joint [% of its move], and whether the run left the small-deflection model
(:mod:`flexlink_sim.model.validity`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flexlink_control.laws import plugins
from flexlink_control.laws.energy import EnergyController
from flexlink_control.laws.inverse_dynamics import InverseDynamicsController
from flexlink_control.laws.protocol import Controller, Reference, Sample
from flexlink_control.laws.sliding_mode import SlidingModeController
from flexlink_control.node import spec
from flexlink_control.reference.shaping import SHAPERS, Shaper
from flexlink_control.reference.trajectory import ReferenceSchedule
from flexlink_control.suite.experiment import load_experiment
from flexlink_msgs_py.errors import ConfigurationError
from flexlink_sim.model.dynamics import ArmModel, build_model
from flexlink_sim.model.params import load_preset
from flexlink_sim.model.validity import ValidityBound, deflection_figures, outside
from flexlink_sim.node.robot_parameters import FIRST
from flexlink_sim.simulation.simulator import Disturbance, MeasurementNoise, SimConfig, Simulator

__all__ = ["MOVES", "RESIDUAL_WINDOW_S", "Move", "RunMetrics", "run", "study"]

RESIDUAL_WINDOW_S = 5.0
DT = 1e-3


@dataclass(frozen=True)
class Move:
    """A rest-to-rest move of one preset, and the controllers it is run with."""

    preset: str
    target: tuple[float, ...]  # [rad], from θ = 0
    duration: float  # T [s]
    controllers: tuple[str, ...]


#: deluca: both joints 0.5 rad in 2 s (the first locked mode at the target is 0.4425 Hz:
#: 0.88 of a period); single: 0.5 rad in 0.5 s (1.7 periods of its 3.49 Hz mode)
MOVES = (
    Move("deluca", (0.5, 0.5), 2.0, ("joint_pd", "energy", "inverse_dynamics", "sliding_mode", "lqr")),
    Move("single", (0.5,), 0.5, ("joint_pd", "energy", "inverse_dynamics", "sliding_mode", "lqr")),
)

#: where each law's gains come from: a shipped experiment, or (no experiment of that law
#: on that arm) the gains given here: single's joint PD has its energy law's K_p, K_d
#: and no strain feedback; its LQR the weights of deluca's
GAINS_FROM: dict[tuple[str, str], str | dict[str, Any]] = {
    ("single", "joint_pd"): {"kp": [0.06], "kd": [0.02], "ks": [0.0]},
    ("single", "lqr"): {"q_theta": 100.0, "q_modes": 0.0, "q_theta_dot": 1.0, "q_modes_dot": 1.0, "r": 1.0},
    ("deluca", "joint_pd"): "deluca_joint_pd_disturbed.yaml",
    ("deluca", "energy"): "deluca_energy.yaml",
    ("deluca", "inverse_dynamics"): "deluca_inverse_dynamics.yaml",
    ("deluca", "sliding_mode"): "deluca_sliding_mode.yaml",
    ("deluca", "lqr"): "deluca_lqr_kf_disturbed.yaml",
    ("single", "energy"): "single_energy.yaml",
    ("single", "inverse_dynamics"): "single_inverse_dynamics.yaml",
    ("single", "sliding_mode"): "single_sliding_mode.yaml",
}


@dataclass(frozen=True)
class RunMetrics:
    preset: str
    controller: str
    shaper: str  # "" for none
    move_time_s: float
    shaper_delay_s: float
    residual_tip_rms_m: float
    residual_tip_peak_m: float
    peak_torque_nm: tuple[float, ...]
    rms_torque_nm: tuple[float, ...]
    overshoot_pct: tuple[float, ...]
    left_model: bool
    t: np.ndarray = dataclasses.field(repr=False, compare=False)
    tip_deflection_m: np.ndarray = dataclasses.field(repr=False, compare=False)

    def to_json(self) -> dict[str, Any]:
        return {k: v for k, v in dataclasses.asdict(self).items() if k not in ("t", "tip_deflection_m")}


def controller_values(move: Move, name: str, experiments: Path, shaper: str) -> dict[str, Any]:
    """The controller's parameters: the experiment's gains, the move's target as set-point."""
    source = GAINS_FROM[move.preset, name]
    if isinstance(source, str):
        exp = load_experiment(experiments / source)
        given = {k: v for k, v in exp.controller.items() if k not in ("name", "state_source")}
    else:
        given = dict(source)
    given.update(setpoint=list(move.target), shaper=shaper, rate_hz=1.0 / DT)
    table = spec.table(name).without(*FIRST)
    return table.validate(
        {k: v for k, v in given.items() if k in {p.name for p in table}},
        {"n": len(move.target), "lockstep": 1},
    )


def make_law(model: ArmModel, name: str, values: Mapping[str, Any]) -> Controller:
    """The law a controller node of ``name`` builds on configure (the four seed laws are
    built by their node classes; the baselines and plugins by their plugin)."""
    gains = spec.make_gains(name, values)
    if name == "energy":
        return EnergyController(gains)
    if name == "inverse_dynamics":
        return InverseDynamicsController(model, gains)
    if name == "sliding_mode":
        return SlidingModeController(model, gains)
    plugin = plugins.get(name)
    assert plugin.make_law is not None
    return plugin.make_law(model, gains, values)


def tip_deflection(model: ArmModel, q: np.ndarray) -> np.ndarray:
    """|p(θ, v) − p(θ, 0)| per sample [m]: how far the tip is from the rigid arm's."""
    n = model.n_links
    rigid = q.copy()
    rigid[:, n:] = 0.0
    kin = model.kinematics
    return np.array(
        [np.linalg.norm(kin.tip_position(a) - kin.tip_position(b)) for a, b in zip(q, rigid, strict=True)]
    )


def run(move: Move, name: str, shaper: str, experiments: Path, model: ArmModel | None = None) -> RunMetrics:
    """One run of the study (see the module docstring)."""
    model = model or build_model(load_preset(move.preset))
    n, N = model.n_links, model.n_coordinates
    values = controller_values(move, name, experiments, shaper)
    law = make_law(model, name, values)
    law.reset()
    target = np.array(move.target)
    shaping: Shaper | None = spec.shaper_for(model, values)
    schedule = ReferenceSchedule(Reference.setpoint(np.zeros(n)), shaping)
    zero = np.zeros((1, n))
    schedule.follow(0.0, [move.duration], target[None, :], zero, zero)
    delay = shaping.duration if shaping is not None else 0.0
    end = move.duration + delay
    steps = round((end + RESIDUAL_WINDOW_S) / DT)
    config = SimConfig(
        dt=DT,
        x0=np.zeros(2 * N),
        max_effort=np.array(values["max_effort"]),
        gauges=tuple((i, 0.0) for i in range(n)),
        disturbance=Disturbance.none(n),
        noise=MeasurementNoise.none(n, n),
    )
    sim = Simulator(model, config)
    C = sim.strain_matrix
    qs, taus = np.empty((steps + 1, N)), np.empty((steps, n))
    qs[0] = sim.x[:N]
    for k in range(steps):
        q, qd = sim.x[:N], sim.x[N:]
        sample = Sample(sim.time, q[:n], qd[:n], q=q, qd=qd, strain=C @ q, strain_rate=C @ qd)
        tau = sim.saturate(law.compute(sample, schedule.sample(sim.time)).tau)
        taus[k] = tau
        if not sim.step(tau):
            raise ConfigurationError(f"{move.preset}/{name}/{shaper or 'unshaped'}: diverged: {sim.diverged}")
        qs[k + 1] = sim.x[:N]
    t = DT * np.arange(steps + 1)
    deflection = tip_deflection(model, qs)
    window = t >= end
    theta = qs[:, :n]
    overshoot = [
        float(max(0.0, np.max((theta[:, j] - target[j]) * np.sign(target[j]))) / abs(target[j]) * 100)
        for j in range(n)
    ]
    return RunMetrics(
        preset=move.preset,
        controller=name,
        shaper=shaper,
        move_time_s=float(end),
        shaper_delay_s=float(delay),
        residual_tip_rms_m=float(np.sqrt(np.mean(deflection[window] ** 2))),
        residual_tip_peak_m=float(deflection[window].max()),
        peak_torque_nm=tuple(float(x) for x in np.abs(taus).max(axis=0)),
        rms_torque_nm=tuple(float(x) for x in np.sqrt(np.mean(taus**2, axis=0))),
        overshoot_pct=tuple(overshoot),
        left_model=bool(np.any(outside(ValidityBound(), *deflection_figures(model.kinematics, qs)))),
        t=t,
        tip_deflection_m=deflection,
    )


def study(
    experiments: Path, moves: tuple[Move, ...] = MOVES, shapers: tuple[str, ...] = ("", *SHAPERS)
) -> list[RunMetrics]:
    """Every move × controller × shaper."""
    out = []
    for move in moves:
        model = build_model(load_preset(move.preset))
        for name in move.controllers:
            for shaper in shapers:
                out.append(run(move, name, shaper, experiments, model))
    return out


def ratios(results: list[RunMetrics]) -> dict[tuple[str, str, str], float]:
    """Residual tip RMS shaped / unshaped per (preset, controller, shaper)."""
    base: Mapping[tuple[str, str], float] = {
        (r.preset, r.controller): r.residual_tip_rms_m for r in results if not r.shaper
    }
    return {
        (r.preset, r.controller, r.shaper): r.residual_tip_rms_m / base[r.preset, r.controller]
        for r in results
        if r.shaper and base.get((r.preset, r.controller))
    }
