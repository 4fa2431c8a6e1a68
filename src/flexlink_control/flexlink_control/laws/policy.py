"""A learned policy as a controller of the suite (pure: no ROS import).

The ``policy`` plugin puts any callable ``observation → torques`` in front of the
suite, unchanged from where it was trained: the observation is built exactly as the
Gymnasium environment builds it (:func:`observation_vector`, the layout of
:mod:`flexlink_control.envs.arm`, with one strain gauge at the base of each link, the
environment's default): joint angles, joint rates, base strains, the reference θ_d.

Parameters (fixed at launch):

* ``policy``: ``package.module:name``, an importable path. ``name`` is the callable
  itself, or, with ``policy_file``, a factory called once with that path that returns
  the callable (:class:`LinearPolicy` reads its weights so).
* ``policy_file``: a file the factory reads ('' for none).

The torque is what the callable returns, which must be n finite numbers; anything else
is a :class:`~flexlink_control.laws.protocol.LawError` (the node commands zero torque
and says why). The node saturates it at its ``max_effort``, as it saturates every law.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexlink_control.laws.plugins import ControllerPlugin, PluginError
from flexlink_control.laws.protocol import ControlOutput, LawError, Reference, Sample
from flexlink_msgs_py.parameters.table import Param
from flexlink_sim.model.dynamics import ArmModel

__all__ = [
    "POLICY",
    "LinearPolicy",
    "PolicyController",
    "PolicyGains",
    "load_policy",
    "observation_vector",
    "zero_policy",
]

FloatArray = NDArray[np.float64]
Policy = Callable[[FloatArray], Any]


def observation_vector(
    theta: FloatArray,
    theta_dot: FloatArray,
    strain: FloatArray,
    target: FloatArray,
    modes: tuple[FloatArray, FloatArray] | None = None,
) -> FloatArray:
    """The environment's observation: θ, θ̇, strain, θ_d (and v, v̇ if ``modes``), each
    ``(k,)`` or ``(k, B)``, stacked along the first axis."""
    parts = [theta, theta_dot, strain, target, *(modes or ())]
    return np.concatenate(parts, axis=0)


def zero_policy(obs: FloatArray) -> FloatArray:
    """The untrained policy, the plugin's default: no torque (the observation of an
    n-link arm with one gauge per link has 4n entries)."""
    return np.zeros(len(obs) // 4)


class LinearPolicy:
    """τ = W · obs + b, with W ``(n, size)`` and b ``(n,)`` from an ``.npz`` file (keys
    ``W`` and ``b``), as the example that learns writes them.

    Raises:
        PluginError: the file cannot be read or does not hold a finite W and b."""

    def __init__(self, path: str | Path):
        try:
            with np.load(Path(path)) as data:
                self.W = np.array(data["W"], dtype=float)
                self.b = np.array(data["b"], dtype=float)
        except (OSError, KeyError, ValueError) as exc:
            raise PluginError(f"policy_file {path}: {exc}") from None
        if self.W.ndim != 2 or self.b.shape != (self.W.shape[0],):
            shapes = f"{self.W.shape}, {self.b.shape}"
            raise PluginError(f"policy_file {path}: W must be (n, size) and b (n,), got {shapes}")
        if not (np.all(np.isfinite(self.W)) and np.all(np.isfinite(self.b))):
            raise PluginError(f"policy_file {path}: W and b must be finite")

    def __call__(self, obs: FloatArray) -> FloatArray:
        return np.asarray(self.W @ obs + self.b, dtype=float)


def load_policy(path: str, policy_file: str = "") -> Policy:
    """The callable at ``package.module:name`` (called with ``policy_file`` if given).

    Raises:
        PluginError: the path is malformed, its import fails, or it is not callable."""
    module_name, _, attr = path.partition(":")
    if not module_name or not attr:
        raise PluginError(f"policy must be 'package.module:name', got {path!r}")
    try:
        obj: Any = importlib.import_module(module_name)
        for part in attr.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError) as exc:
        raise PluginError(f"policy {path}: {exc}") from None
    if policy_file:
        obj = obj(policy_file)
    if not callable(obj):
        raise PluginError(f"policy {path} is not callable")
    return obj  # type: ignore[no-any-return]


@dataclass(frozen=True)
class PolicyGains:
    """The loaded callable and where it came from."""

    path: str
    policy_file: str
    policy: Policy


class PolicyController:
    """The ``policy`` law (module docstring)."""

    inputs = frozenset({"joints", "strain"})

    def __init__(self, gains: PolicyGains, n_links: int):
        self.gains = gains
        self.n = n_links

    def reset(self) -> None:
        """Nothing to reset here (a policy with memory keeps its own)."""

    def compute(self, sample: Sample, reference: Reference) -> ControlOutput:
        if sample.strain is None:
            raise LawError("the policy needs the strain at one gauge per link")
        obs = observation_vector(sample.theta, sample.theta_dot, sample.strain, reference.theta)
        try:
            tau = np.asarray(self.gains.policy(obs), dtype=float).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise LawError(f"the policy's torque is not {self.n} numbers: {exc}") from None
        if tau.shape != (self.n,) or not np.all(np.isfinite(tau)):
            raise LawError(f"the policy's torque must be {self.n} finite numbers, got {tau!r}")
        return ControlOutput(tau)


def _gains(values: Mapping[str, Any]) -> PolicyGains:
    path, policy_file = str(values["policy"]), str(values["policy_file"])
    return PolicyGains(path, policy_file, load_policy(path, policy_file))


def _law(model: ArmModel, gains: Any, values: Mapping[str, Any]) -> PolicyController:
    return PolicyController(gains, model.n_links)


POLICY = ControllerPlugin(
    name="policy",
    law=PolicyController,
    parameters=(
        Param(
            "policy",
            "str",
            "flexlink_control.laws.policy:zero_policy",
            "the policy: package.module:name of a callable obs -> torques (or, with policy_file, "
            "of a factory of one)",
        ),
        Param("policy_file", "str", "", "a file the policy factory reads ('' for none)"),
    ),
    make_gains=_gains,
    make_law=_law,
    gain_names=frozenset(),
)
