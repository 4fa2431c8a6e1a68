"""The suite's Fast DDS profile, and waiting for reliable readers to acknowledge.

A reliable Fast DDS writer learns what its readers hold from their acknowledgements, and
a reader acknowledges when the writer's heartbeat asks. Fast DDS's default heartbeat
period is 3 s: a simulator that waited for its last steps to be acknowledged before it
exited waited up to 3 s for nothing (measured: 2.0 s on ``joint_states``, the timeout,
then 0.93 s on ``strain``, at the end of every lockstep run), and a sample the recorder
missed was asked for again up to 3 s later. The suite's writers beat every
:data:`HEARTBEAT_PERIOD_S` (about 100 small datagrams a second for a process of ten
reliable writers, beside its thousand messages a second at 1 kHz).

launch.py gives its processes this profile (:data:`PROFILE_ENV`) unless the environment
names one already (that one is used as it is); the real-time host's process adds to it
that it ignores its own endpoints (:mod:`flexlink_msgs_py.runtime.hosting`).

Fast DDS reads the profiles file once per process: the first file a participant of the
process was made under stays in force for every later one, whatever the variable says
then (measured: after a host had run in a pytest worker, two nodes of one later test
there never matched, as the host's profile ignores a participant's own endpoints).
:func:`use_host_profile` records it, and :func:`host_profile_in_force` says so.
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from rclpy.publisher import Publisher

__all__ = [
    "HEARTBEAT_PERIOD_S",
    "PROFILE_ENV",
    "host_profile_in_force",
    "profile",
    "use_host_profile",
    "wait_for_acks",
    "write_profile",
]

#: Fast DDS's variable for an XML profiles file (read when a process's participant is made)
PROFILE_ENV = "FASTDDS_DEFAULT_PROFILES_FILE"

#: the suite's reliable writers' heartbeat period [s] (Fast DDS's default: 3 s)
HEARTBEAT_PERIOD_S = 0.1

_IGNORE_LOCAL = """    <participant profile_name="flexlink_host" is_default_profile="true">
      <rtps>
        <propertiesPolicy>
          <properties>
            <property>
              <name>fastdds.ignore_local_endpoints</name>
              <value>true</value>
            </property>
          </properties>
        </propertiesPolicy>
      </rtps>
    </participant>
"""


def profile(ignore_local_endpoints: bool = False) -> str:
    """The XML profiles file: every writer's heartbeat period; with
    ``ignore_local_endpoints``, a participant that does not match its own process's
    endpoints (the host's)."""
    seconds = int(HEARTBEAT_PERIOD_S)
    nanoseconds = round((HEARTBEAT_PERIOD_S - seconds) * 1e9)
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<dds xmlns="http://www.eprosima.com">\n'
        "  <profiles>\n"
        + (_IGNORE_LOCAL if ignore_local_endpoints else "")
        + '    <data_writer profile_name="flexlink_writer" is_default_profile="true">\n'
        "      <times>\n"
        f"        <heartbeat_period><sec>{seconds}</sec><nanosec>{nanoseconds}</nanosec></heartbeat_period>\n"
        "      </times>\n"
        "    </data_writer>\n"
        "  </profiles>\n"
        "</dds>\n"
    )


def write_profile(directory: Path, ignore_local_endpoints: bool = False) -> Path:
    """:func:`profile` written to ``<directory>/fastdds_profile.xml``; its path."""
    path = directory / "fastdds_profile.xml"
    path.write_text(profile(ignore_local_endpoints), encoding="utf-8")
    return path


_host_profile_used: list[Path] = []


def use_host_profile(directory: Path) -> Path:
    """Write the host's profile (:func:`profile` with ``ignore_local_endpoints``) to
    ``directory`` and name it in :data:`PROFILE_ENV`, for the participants this process
    makes next; its path. From then on :func:`host_profile_in_force` is true."""
    path = write_profile(directory, ignore_local_endpoints=True)
    os.environ[PROFILE_ENV] = str(path)
    _host_profile_used.append(path)
    return path


def host_profile_in_force() -> bool:
    """Whether this process made participants under the host's profile: then every
    participant it makes ignores its own endpoints (two nodes of one context do not
    match), as Fast DDS keeps the first profile it read."""
    return bool(_host_profile_used)


def wait_for_acks(publishers: Iterable[Publisher[Any]], timeout_s: float) -> list[Publisher[Any]]:
    """Wait until every reliable reader of ``publishers`` has acknowledged all they
    published, at most ``timeout_s`` in all; the publishers still not acknowledged.

    They are asked in turn without waiting, not one after the other with a timeout each:
    a reader that has gone without leaving the graph yet (a send_trajectory.py that
    exited, its participant's lease not yet over) never acknowledges, and would have cost
    the full timeout once per publisher."""
    from rclpy.duration import Duration  # here: launch.py writes the profile without rclpy

    pending = list(publishers)
    deadline = time.monotonic() + timeout_s
    now = Duration(seconds=0)
    while pending:
        pending = [pub for pub in pending if not pub.wait_for_all_acked(now)]
        if not pending or time.monotonic() >= deadline:
            break
        time.sleep(0.01)
    return pending
