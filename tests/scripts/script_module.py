"""The command lines (:mod:`flexlink_control.cli`) run as programs, output captured."""

from __future__ import annotations

import subprocess
import sys


def run_script(
    name: str, *args: str, timeout: float = 300.0, domain_id: int | None = None
) -> subprocess.CompletedProcess[str]:
    """Run ``python -m flexlink_control.cli.<name> ARGS`` with this interpreter, output
    captured (text); with ``domain_id``, its suites get that ROS_DOMAIN_ID (``--domain-id``)."""
    cmd = [sys.executable, "-m", f"flexlink_control.cli.{name}", *args]
    if domain_id is not None:
        cmd += ["--domain-id", str(domain_id)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=False)
