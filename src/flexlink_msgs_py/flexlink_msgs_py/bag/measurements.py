"""What an arm's sensors recorded, read from a rosbag2: the measured joints with the
torque applied, and the strain (uses ``rosbags`` only, no ROS graph).

This is what an identification fits (:mod:`flexlink_sim.simulation.identification`): it
needs no simulator topic, so a bag of a real arm that publishes the suite's
``joint_states`` (with effort) and ``strain`` will do. Each ``joint_states`` message k
gives the joints at its stamp t_k and, in its effort, the torque applied over
(t_{k−1}, t_k]: the simulator's ``applied_effort``, a drive's measured or commanded torque.

Times are seconds of the run: sim time in lockstep (the stamps are sim time), sim time
through the recorded ``/clock`` in a real-time run of the simulator (as
:func:`flexlink_msgs_py.bag.reader.read_run` maps them), else seconds since the first
stamp (a real arm's wall clock). Messages of the same stamp (a lockstep re-send) are
read once; junk and foreign layouts are left out, as the reader does.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rosbags.rosbag2 import Reader
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, get_typestore

from flexlink_msgs_py import topics
from flexlink_msgs_py.bag.reader import (
    BagError,
    MissingTopicsError,
    _Clock,
    _relative,
    _series,
    _Skips,
    bag_metadata,
    storage_errors,
)

__all__ = ["Measurements", "read_measurements"]

FloatArray = NDArray[np.float64]
_NS = 1e-9


@dataclass(frozen=True)
class Measurements:
    """The recorded sensors of one run, sample k at ``t[k]``.

    Attributes:
        path: the bag.
        experiment: the launcher's description of the run ({} if the bag has none).
        t: times [s] ``(K,)``, increasing.
        joint_names: ``(n,)``; position [rad], velocity [rad/s], effort [N·m] ``(K, n)``:
            effort[k] is the torque applied over (t[k−1], t[k]].
        gauge_names: ``(G,)``; strain [1/m] ``(K, G)``, NaN where sample k has no strain
            message of its stamp; ``None`` (and no names) when the bag has no strain.
        time_base: ``"sim"`` (lockstep stamps), ``"clock"`` (mapped by ``/clock``) or
            ``"wall"`` (since the first stamp).
    """

    path: Path
    experiment: dict[str, Any]
    t: FloatArray
    joint_names: tuple[str, ...]
    position: FloatArray
    velocity: FloatArray
    effort: FloatArray
    gauge_names: tuple[str, ...]
    strain: FloatArray | None
    time_base: str

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)


def read_measurements(path: Path | str) -> Measurements:
    """The joints, torques and strain recorded in the rosbag2 directory ``path``.

    Raises:
        BagError: no such bag, unreadable storage, or its joint_states cannot be read.
        MissingTopicsError: no ``joint_states``, or its messages carry no effort.
    """
    path = Path(path)
    _, experiment = bag_metadata(path)
    wanted = (topics.JOINT_STATES, topics.STRAIN, topics.CLOCK)
    rows: dict[str, list[tuple[int, Any]]] = {t: [] for t in wanted}
    typestore = get_typestore(Stores.ROS2_KILTED)
    skips = _Skips()
    with storage_errors(path), Reader(path) as reader:
        selected = {c.id: _relative(c.topic) for c in reader.connections if _relative(c.topic) in wanted}
        counts: dict[str, int] = {}
        for c in reader.connections:
            counts[_relative(c.topic)] = counts.get(_relative(c.topic), 0) + c.msgcount
        present = sorted(t for t, c in counts.items() if c > 0)
        if not counts.get(topics.JOINT_STATES):
            raise MissingTopicsError(path, [topics.JOINT_STATES], present)
        chosen = [c for c in reader.connections if c.id in selected]
        for conn, log_ns, raw in reader.messages(connections=chosen):
            topic = selected[conn.id]
            if topic != topics.CLOCK:
                rows[topic].append((log_ns, raw))
                continue
            try:
                rows[topic].append((log_ns, typestore.deserialize_cdr(raw, conn.msgtype)))
            except SerdeError:
                skips.add(topic, "undecodable", log_ns)
    joints = _series(rows[topics.JOINT_STATES], topics.JOINT_STATES, skips)
    if joints is None:
        raise BagError(f"{path}: no {topics.JOINT_STATES} message can be read")
    d = joints.data
    n = len(d.names)
    if d.effort.shape[1] != n:
        raise MissingTopicsError(path, [f"{topics.JOINT_STATES} effort (the torque applied)"], present)
    clock = None if experiment.get("mode") == "lockstep" else _Clock(joints, rows[topics.CLOCK])
    if clock is None:  # lockstep: the stamps are sim time
        t, base = d.stamp_ns * _NS, "sim"
    elif clock.mapped:
        t, base = clock.stamps(d.stamp_ns, joints.logs), "clock"
    else:
        t, base = (d.stamp_ns - d.stamp_ns.min()) * _NS, "wall"
    order = np.argsort(t, kind="stable")
    keep = order[np.concatenate([[True], np.diff(t[order]) > 0])]  # one message per stamp
    stamps = d.stamp_ns[keep]
    strain = None
    gauges: tuple[str, ...] = ()
    measured = _series(rows[topics.STRAIN], topics.STRAIN, skips)
    if measured is not None:
        gauges = tuple(measured.data.names)
        by_stamp = {int(s): i for i, s in enumerate(measured.data.stamp_ns.tolist())}
        strain = np.full((keep.size, len(gauges)), np.nan)
        for k, s in enumerate(stamps.tolist()):
            i = by_stamp.get(int(s))
            if i is not None:
                strain[k] = measured.data.position[i]
    return Measurements(
        path=path,
        experiment=experiment,
        t=np.asarray(t[keep], dtype=float),
        joint_names=tuple(d.names),
        position=d.position[keep],
        velocity=d.velocity[keep],
        effort=d.effort[keep],
        gauge_names=gauges,
        strain=strain,
        time_base=base,
    )
