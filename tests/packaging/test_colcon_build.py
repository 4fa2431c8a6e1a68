"""The four packages build as ament_python packages with colcon, as in a ROS 2 workspace,
and the installed executable runs from ``install/<pkg>/lib/<pkg>/`` (what ``ros2 run``
executes)."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ["flexlink_control", "flexlink_estimation", "flexlink_msgs_py", "flexlink_sim"]
COLCON = Path(sys.executable).parent / "colcon"


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    if not COLCON.exists():
        pytest.fail(f"colcon not found at {COLCON}; run scripts/setup_env.sh")
    ws = tmp_path_factory.mktemp("ws")
    out = subprocess.run(
        [
            str(COLCON),
            "--log-base",
            "log",
            "build",
            "--base-paths",
            str(ROOT / "src"),
            "--build-base",
            "build",
            "--install-base",
            "install",
        ],
        cwd=ws,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert "4 packages finished" in out.stdout, out.stdout
    return ws


def in_workspace(ws, command):
    """Run ``command`` in bash with the workspace's install/setup.bash sourced."""
    return subprocess.run(
        ["bash", "-c", f"source install/setup.bash && {command}"],
        cwd=ws,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


def test_every_package_is_installed_with_its_ament_markers(workspace):
    install = workspace / "install"
    for pkg in PACKAGES:
        assert (install / pkg / "share" / pkg / "package.xml").is_file()
        assert (install / pkg / "share" / "ament_index" / "resource_index" / "packages" / pkg).is_file()
        assert (install / pkg / "lib" / "python3.11" / "site-packages" / pkg / "__init__.py").is_file()
    presets = sorted(
        p.name for p in (install / "flexlink_sim" / "share" / "flexlink_sim" / "presets").iterdir()
    )
    assert presets == ["book.yaml", "deluca.yaml", "single.yaml"]


def test_rviz_config_is_installed_and_shows_the_simulators_topics(workspace):
    """The RViz 2 view is in share/flexlink_sim/rviz, parses, is in the simulator's frame,
    and displays the interface's marker and tip topics, best effort (compatible with the
    real-time and lockstep publishers alike)."""
    import yaml

    from flexlink_msgs_py import topics

    path = workspace / "install" / "flexlink_sim" / "share" / "flexlink_sim" / "rviz" / "flexlink.rviz"
    config = yaml.safe_load(path.read_text())
    manager = config["Visualization Manager"]
    assert manager["Global Options"]["Fixed Frame"] == "base_link"
    shown = {d["Class"]: d["Topic"] for d in manager["Displays"] if "Topic" in d}
    assert shown["rviz_default_plugins/Marker"]["Value"] == "/" + topics.ARM_MARKER
    assert shown["rviz_default_plugins/PointStamped"]["Value"] == "/" + topics.END_EFFECTOR
    assert {t["Reliability Policy"] for t in shown.values()} == {"Best Effort"}


def test_installed_executable_runs(workspace):
    exe = workspace / "install" / "flexlink_sim" / "lib" / "flexlink_sim" / "robot_info"
    assert exe.is_file()
    helped = in_workspace(workspace, f"{exe} --help")
    assert helped.returncode == 0, helped.stderr
    assert "--preset" in helped.stdout
    ran = in_workspace(workspace, f"{exe} --preset book --json")
    assert ran.returncode == 0, ran.stderr
    assert json.loads(ran.stdout)["positive_definite"] is False


def test_installed_copy_is_the_one_imported(workspace):
    out = in_workspace(workspace, f"{sys.executable} -c 'import flexlink_sim; print(flexlink_sim.__file__)'")
    assert out.returncode == 0, out.stderr
    assert str(workspace / "install") in out.stdout


def test_build_leaves_the_source_tree_clean(workspace):
    leftovers = list((ROOT / "src").rglob("*.egg-info"))
    assert leftovers == [], leftovers
    if shutil.which("git"):
        status = subprocess.run(
            ["git", "status", "--porcelain", "--", "src"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            check=False,
        )
        assert "build/" not in status.stdout
        assert "install/" not in status.stdout


@pytest.mark.parametrize(
    ("pkg", "exe", "message"),
    [
        ("flexlink_sim", "simulator", "book, deluca, single"),
        ("flexlink_control", "inverse_dynamics", "book, deluca, single"),
        ("flexlink_control", "sliding_mode", "book, deluca, single"),
        ("flexlink_control", "energy", "book, deluca, single"),
        ("flexlink_control", "force", "book, deluca, single"),
        ("flexlink_msgs_py", "recorder", "'bag' is required"),
        ("flexlink_estimation", "estimator", "book, deluca, single"),
    ],
)
def test_installed_node_executables_start_and_validate_parameters(workspace, pkg, exe, message):
    """What ``ros2 run <pkg> <exe> --ros-args ...`` executes: a bad parameter is a clear
    error and exit code 2, which proves the executable imports and parses its parameters."""
    path = workspace / "install" / pkg / "lib" / pkg / exe
    assert path.is_file()
    arg = "-p preset:=no_such_preset" if exe != "recorder" else ""
    out = in_workspace(workspace, f"ROS_DOMAIN_ID=199 {path} --ros-args {arg}")
    assert out.returncode == 2, out.stdout + out.stderr
    assert message in out.stderr
