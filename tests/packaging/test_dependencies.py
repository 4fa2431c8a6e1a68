"""Each package declares what it imports: every third-party top-level import of its modules
is an exec_depend of its package.xml (a rosdep key) and, where PyPI has it, in its
setup.py's install_requires."""

import ast
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("flexlink_msgs_py", "flexlink_sim", "flexlink_estimation", "flexlink_control")
#: import name → (rosdep key, PyPI name or None for a ROS package)
KEYS = {
    "numpy": ("python3-numpy", "numpy"),
    "scipy": ("python3-scipy", "scipy"),
    "yaml": ("python3-yaml", "PyYAML"),
    "numba": ("python3-numba", "numba"),
    "matplotlib": ("python3-matplotlib", "matplotlib"),
    "PIL": ("python3-pil", "Pillow"),
    "dask": ("python3-dask", "dask"),
    "distributed": ("python3-distributed", "distributed"),
    "rosbags": ("python3-rosbags-pip", "rosbags"),
    "mcap": ("python3-mcap-pip", "mcap"),
    "filterpy": ("python3-filterpy-pip", "filterpy"),
    "gymnasium": ("python3-gymnasium-pip", "gymnasium"),
    "setproctitle": ("python3-setproctitle", "setproctitle"),
}


def imports_of(package: str) -> set[str]:
    out = set()
    for path in (ROOT / "src" / package / package).rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                out |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                out.add(node.module.split(".")[0])
    return {m for m in out if m not in sys.stdlib_module_names and m not in ("__future__", package)}


@pytest.mark.parametrize("package", PACKAGES)
def test_package_xml_and_setup_declare_every_import(package):
    xml = (ROOT / "src" / package / "package.xml").read_text(encoding="utf-8")
    depends = set(re.findall(r"<exec_depend>([^<]+)</exec_depend>", xml))
    setup = (ROOT / "src" / package / "setup.py").read_text(encoding="utf-8")
    (requires,) = re.findall(r"install_requires=\[([^\]]*)\]", setup)
    pypi = set(re.findall(r'"([^"]+)"', requires))
    for name in sorted(imports_of(package)):
        key, pip_name = KEYS.get(name, (name, None))  # a ROS package or a flexlink one: its own name
        assert key in depends, f"{package}/package.xml: {name} is imported, {key} is not an exec_depend"
        if pip_name is not None:
            assert pip_name in pypi, f"{package}/setup.py: {name} is imported, {pip_name} is not required"
