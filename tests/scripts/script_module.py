"""The files of scripts/: as modules, so tests can call their functions, or run as programs."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path
from types import ModuleType

SCRIPTS = Path(__file__).resolve().parents[2] / "scripts"


def load_script(name: str) -> ModuleType:
    """``scripts/<name>.py`` as the module ``flexlink_<name>_script`` (loaded once)."""
    module_name = f"flexlink_{name}_script"
    if module_name in sys.modules:
        return sys.modules[module_name]
    spec = importlib.util.spec_from_file_location(module_name, SCRIPTS / f"{name}.py")
    assert spec is not None
    assert spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module
    spec.loader.exec_module(module)
    return module


def run_script(
    name: str, *args: str, timeout: float = 300.0, domain_id: int | None = None
) -> subprocess.CompletedProcess[str]:
    """Run ``scripts/<name>.py ARGS`` with this interpreter, output captured (text); with
    ``domain_id``, its suites get that ROS_DOMAIN_ID (``--domain-id``)."""
    cmd = [sys.executable, str(SCRIPTS / f"{name}.py"), *args]
    if domain_id is not None:
        cmd += ["--domain-id", str(domain_id)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=False)
