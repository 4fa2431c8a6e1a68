#!/usr/bin/env python3
"""One suite on two "hosts": a robot computer and a control PC, as two network namespaces.

    sudo .venv/bin/python scripts/split_hosts.py experiments/seed_5_3_4_2_sliding_mode.yaml \\
        --lockstep --duration 1 --bag bags/split

The robot namespace runs the simulator and the recorder, the control namespace the
estimator and the controllers (``launch.py --only``). The two are joined by a veth pair,
10.X.Y.1 (robot) and 10.X.Y.2 (control), and share no loopback, so every message between
them crosses the link. Fast DDS runs over UDPv4 only (launch.py's default), so no shared
memory can carry a message past the link either.

Discovery (``--discovery``), as on two real machines:

- ``multicast`` (default): ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` (``launch.py
  --network``). The participants find each other by multicast on the link. Each namespace
  gets a route for 224.0.0.0/4 via its veth: with no route at all, a multicast send fails
  with "network unreachable". On a real network the default route serves.
- ``static-peers``: ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and ``ROS_STATIC_PEERS=<the
  other host>``. Unicast only, for networks that drop multicast (many Wi-Fi and managed
  switches). Both sides must name each other.

Both sides use the same ``ROS_DOMAIN_ID``.

Prints what went over the link and the simulator's summary. Exit 0 when the run completed
on both sides, 1 when a side failed, 2 for bad usage, and 3 when this machine does not
allow network namespaces (not root, no CAP_NET_ADMIN, no ``ip``). The namespaces and the
veth pair are removed on every exit.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from flexlink_msgs_py.errors import FlexlinkError

LAUNCH = ("-m", "flexlink_control.cli.launch")  # after the interpreter
EXIT_FAILED, EXIT_USAGE, EXIT_UNSUPPORTED = 1, 2, 3
ROBOT_PARTS = ("simulator", "recorder")
CONTROL_PARTS = ("estimator", "controllers")


class NamespaceError(FlexlinkError):
    """Network namespaces cannot be made here; the message says why."""


@dataclass(frozen=True)
class Host:
    name: str  # the network namespace
    device: str  # its end of the veth pair
    address: str  # its IPv4 address on the link


def _ip(*args: str) -> None:
    out = subprocess.run(["ip", *args], capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise NamespaceError(f"ip {' '.join(args)}: {out.stderr.strip() or f'exit {out.returncode}'}")


def make_link(tag: int) -> tuple[Host, Host]:
    """Two namespaces joined by a veth pair on 10.(200 + tag // 250).(tag % 250).0/24.

    Raises:
        NamespaceError: ``ip`` is missing or may not do it (the namespaces made so far are
            removed).
    """
    if shutil.which("ip") is None:
        raise NamespaceError("no 'ip' command (iproute2) on this machine")
    net = f"10.{200 + tag // 250 % 50}.{tag % 250}"
    robot = Host(f"flexlink_{tag}_robot", f"flr{tag}", f"{net}.1")
    control = Host(f"flexlink_{tag}_control", f"flc{tag}", f"{net}.2")
    try:
        for host in (robot, control):
            _ip("netns", "add", host.name)
        _ip("link", "add", robot.device, "type", "veth", "peer", "name", control.device)
        for host in (robot, control):
            _ip("link", "set", host.device, "netns", host.name)
            _ip("-n", host.name, "addr", "add", f"{host.address}/24", "dev", host.device)
            _ip("-n", host.name, "link", "set", "lo", "up")
            _ip("-n", host.name, "link", "set", host.device, "up")
            _ip("-n", host.name, "route", "add", "224.0.0.0/4", "dev", host.device)
    except NamespaceError:
        remove_link(robot, control)
        raise
    return robot, control


def remove_link(*hosts: Host) -> None:
    """Delete the namespaces (the veth pair goes with them); absent ones are skipped."""
    for host in hosts:
        subprocess.run(["ip", "netns", "del", host.name], capture_output=True, check=False)


def link_bytes(host: Host) -> dict[str, int]:
    """Bytes and packets sent and received on ``host``'s end of the link."""
    out = {}
    for key in ("tx_bytes", "rx_bytes", "tx_packets", "rx_packets"):
        cmd = ["ip", "netns", "exec", host.name, "cat", f"/sys/class/net/{host.device}/statistics/{key}"]
        out[key] = int(subprocess.run(cmd, capture_output=True, text=True, check=True).stdout)
    return out


def side_env(discovery: str, peer: Host) -> tuple[dict[str, str], list[str]]:
    """Environment and launch.py options of one side, for the discovery mode."""
    env = {
        k: v for k, v in os.environ.items() if k not in ("ROS_STATIC_PEERS", "ROS_AUTOMATIC_DISCOVERY_RANGE")
    }
    if discovery == "static-peers":
        env["ROS_STATIC_PEERS"] = peer.address
        return env, []  # launch.py keeps the range at LOCALHOST
    return env, ["--network"]


def run(args: argparse.Namespace) -> int:
    tag = args.tag if args.tag is not None else os.getpid() % 10_000
    robot, control = make_link(tag)
    children: list[subprocess.Popen[str]] = []
    try:
        # both sides the same options, --bag too: the control side's controllers then wait
        # for the recorder's readers (a split run's bag once lacked its first 16 commands)
        common = [str(args.experiment), "--domain-id", str(args.domain_id)]
        common += ["--bag", str(args.bag)] if args.bag else []
        if args.lockstep:
            common.append("--lockstep")
        if args.duration is not None:
            common += ["--duration", str(args.duration)]
        sides = []
        robot_parts = ROBOT_PARTS if args.bag else ROBOT_PARTS[:1]
        for host, peer, parts in (
            (control, robot, CONTROL_PARTS),
            (robot, control, robot_parts),
        ):
            env, options = side_env(args.discovery, peer)
            cmd = ["ip", "netns", "exec", host.name, sys.executable, *LAUNCH, *common, *options]
            cmd += ["--only", *parts]
            proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
            children.append(proc)
            sides.append((host, proc))
        (control_host, control_proc), (robot_host, robot_proc) = sides
        try:
            robot_out, _ = robot_proc.communicate(timeout=args.timeout)
        except subprocess.TimeoutExpired:
            robot_proc.send_signal(signal.SIGINT)
            robot_out, _ = robot_proc.communicate(timeout=30)
            print(f"split_hosts: the robot side did not finish in {args.timeout:g} s", file=sys.stderr)
        # the control side's normal end; SIGTERM, not SIGINT: a shell without job control
        # starts background jobs with SIGINT ignored, and the launcher then cannot see it
        control_proc.send_signal(signal.SIGTERM)
        control_out, _ = control_proc.communicate(timeout=30)
        traffic = {robot_host.name: link_bytes(robot_host), control_host.name: link_bytes(control_host)}
    finally:
        for proc in children:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        remove_link(robot, control)
    print(f"split_hosts: robot {robot.address} ({robot.name}): {', '.join(robot_parts)}")
    print(f"split_hosts: control {control.address} ({control.name}): {', '.join(CONTROL_PARTS)}")
    print(f"split_hosts: discovery {args.discovery}, domain {args.domain_id}")
    for line in robot_out.splitlines():
        if "] [simulator]: done:" in line or line.startswith("launch: done"):
            print(f"split_hosts: robot: {line}")
    sent = traffic[robot.name]
    print(
        f"split_hosts: link: robot → control {sent['tx_bytes']} B in {sent['tx_packets']} packets, "
        f"control → robot {sent['rx_bytes']} B in {sent['rx_packets']} packets"
    )
    if args.json:
        args.json.write_text(
            json.dumps(
                {
                    "traffic": traffic,
                    "robot_rc": robot_proc.returncode,
                    "control_rc": control_proc.returncode,
                },
                indent=2,
            )
        )
    failed = [
        (n, p.returncode, out)
        for n, p, out in (("robot", robot_proc, robot_out), ("control", control_proc, control_out))
        if p.returncode
    ]
    for name, rc, out in failed:
        print(f"split_hosts: the {name} side exited with {rc}:\n{out}", file=sys.stderr)
    if failed and not control_proc.returncode:  # what the other side saw, to tell why
        print(f"split_hosts: the control side's output:\n{control_out}", file=sys.stderr)
    return EXIT_FAILED if failed else 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("experiment", type=Path, help="experiment YAML (see experiments/)")
    parser.add_argument("--lockstep", action="store_true", help="lockstep timing (default: real time)")
    parser.add_argument("--duration", type=float, help="simulated seconds (overrides the experiment)")
    parser.add_argument("--bag", type=Path, help="record on the robot side into this new directory")
    parser.add_argument("--discovery", choices=("multicast", "static-peers"), default="multicast")
    parser.add_argument("--domain-id", type=int, default=0, help="ROS_DOMAIN_ID of both sides (0-232)")
    parser.add_argument("--timeout", type=float, default=300.0, help="wall seconds the robot side may take")
    parser.add_argument("--tag", type=int, help="names the namespaces and the subnet (default: from the PID)")
    parser.add_argument("--json", type=Path, help="write the link's counters and exit codes here")
    args = parser.parse_args(argv)
    if not 0 <= args.domain_id <= 232:
        parser.error("--domain-id must be in 0..232")
    if not args.experiment.is_file():
        print(f"split_hosts: {args.experiment}: no such file", file=sys.stderr)
        return EXIT_USAGE
    if args.bag is not None and args.bag.exists():
        print(f"split_hosts: --bag {args.bag} exists already; give a new directory", file=sys.stderr)
        return EXIT_USAGE
    start = time.monotonic()
    # SIGTERM unwinds like an error, so the namespaces and the children still go
    signal.signal(signal.SIGTERM, lambda signum, _frame: sys.exit(128 + signum))
    try:
        rc = run(args)
    except NamespaceError as exc:
        print(f"split_hosts: network namespaces are not available here: {exc}", file=sys.stderr)
        return EXIT_UNSUPPORTED
    print(f"split_hosts: {time.monotonic() - start:.1f} s wall")
    return rc


if __name__ == "__main__":
    sys.exit(main())
