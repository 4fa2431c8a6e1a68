"""Shared fixtures: built models of every preset (building solves the mode shapes once)."""

import dataclasses
import sys
import warnings
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from flexlink_sim.model.dynamics import ArmModel, NonPhysicalModelWarning, build_model
from flexlink_sim.model.params import PRESETS, load_preset

_MODELS: dict[str, ArmModel] = {}


#: the physical presets and each with its geometric stiffness switched the other way
PHYSICAL_VARIANTS = ("deluca", "single", "deluca+geometric", "single-geometric")


def model_of(name: str) -> ArmModel:
    """A preset's model; ``name+geometric`` / ``name-geometric``: with the geometric
    stiffness on / off whatever the preset says."""
    if name not in _MODELS:
        preset, sign, _ = name.partition("+") if "+" in name else name.partition("-")
        params = load_preset(preset)
        if sign:
            params = dataclasses.replace(params, geometric_stiffness=sign == "+")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NonPhysicalModelWarning)
            _MODELS[name] = build_model(params)
    return _MODELS[name]


def within_range(model: ArmModel, q: np.ndarray, max_tip_slope: float = 0.5) -> np.ndarray:
    """q with its modal part scaled so that no link-tip slope exceeds ``max_tip_slope``
    [rad], for a model with the geometric stiffness: its M keeps the foreshortening to
    second order in v and is positive definite up to slopes of ~1 rad (random modal
    amplitudes of 0.3 are several radians on ``single``); other models: q unchanged."""
    if not model.params.geometric_stiffness:
        return q
    q = np.array(q, dtype=float)
    slope = float(np.abs(model.kinematics.tip_slopes(q[: model.n_coordinates])).max())
    q[model.n_links : model.n_coordinates] *= min(1.0, max_tip_slope / max(slope, 1e-300))
    return q


@pytest.fixture(params=PRESETS)
def any_model(request: pytest.FixtureRequest) -> ArmModel:
    return model_of(request.param)


@pytest.fixture(params=PHYSICAL_VARIANTS)
def physical_model(request: pytest.FixtureRequest) -> ArmModel:
    return model_of(request.param)


@pytest.fixture
def deluca() -> ArmModel:
    return model_of("deluca")


@pytest.fixture
def book() -> ArmModel:
    return model_of("book")


@pytest.fixture(scope="session")
def importable_by_workers() -> Iterator[None]:
    """Dask workers that can import the test modules as pytest names them (``tests.…``:
    dask sends a function by reference), from any working directory: a worker process
    spawned while this is in effect starts with this process's ``sys.path``."""
    root = str(Path(__file__).resolve().parents[1])
    sys.path.insert(0, root)
    yield
    sys.path.remove(root)


# -- tiers ----------------------------------------------------------------------------
#: the test tiers (docs/testing.md): the quick loop is ``-m "not process and not realtime"``
TIERS = {
    "unit": "pure: no ROS, no subprocess",
    "ros": "real rclpy nodes spun in this process",
    "process": "subprocesses: a program, the process boundary or signals",
    "realtime": "wall-clock behaviour (the figures themselves are bench.py's and soak.py's)",
}
#: a test file's tier when none of its tests says otherwise, by its directory under tests/
_TIER_OF_DIRECTORY = {"integration": "ros", "scripts": "process", "packaging": "process"}


def pytest_configure(config: pytest.Config) -> None:
    for tier, what in TIERS.items():
        config.addinivalue_line("markers", f"{tier}: tier: {what}")
    config.addinivalue_line(
        "markers",
        "machine: loads the whole machine (busy loops): scripts/test.sh runs these alone, after "
        "the others, so that no other test shares the load it makes",
    )
    # pytest-xdist's, known also when it is not loaded (-p no:xdist)
    config.addinivalue_line("markers", "xdist_group(name): tests of one group run on one worker")
    config.addinivalue_line(
        "markers",
        "host_in_process: runs the real-time host in the test's process: its Fast DDS profile then "
        "stays in force there (flexlink_msgs_py.runtime.fastdds), so these run after every other "
        "test of their worker",
    )


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Give every test one tier of :data:`TIERS`: its own marker (or its module's), else
    ``ros`` if it spins nodes (the ``ros`` fixture), else its directory's; a test of
    ``integration/`` that spins no node here starts its nodes as programs: ``process``."""
    tests = Path(__file__).resolve().parent
    for item in items:
        marked = [m.name for m in item.iter_markers() if m.name in TIERS]
        if "realtime" in marked:  # one at a time (pytest-xdist --dist loadgroup): not two wall clocks racing
            item.add_marker(pytest.mark.xdist_group("realtime"))
        if marked:
            continue
        top = Path(item.path).resolve().relative_to(tests).parts[0]
        tier = _TIER_OF_DIRECTORY.get(top, "unit")
        spins = "ros" in getattr(item, "fixturenames", ())
        if tier == "unit" and spins:
            tier = "ros"
        elif tier == "ros" and not spins:
            tier = "process"
        item.add_marker(tier)
    _host_in_process_last(items)  # after the groups above are given: it refuses a grouped one


def _host_in_process_last(items: list[pytest.Item]) -> None:
    """Put the tests that run the host in this process after all others, in their order.
    pytest-xdist sends work in collection order, so no worker gets another test after
    one of these; a group (``xdist_group``) is sent as one unit, where its first test
    stands, so none of these may be in one."""
    hosts = [item for item in items if item.get_closest_marker("host_in_process") is not None]
    grouped = [item.nodeid for item in hosts if item.get_closest_marker("xdist_group") is not None]
    if grouped:
        raise pytest.UsageError(f"host_in_process tests cannot be in an xdist_group: {grouped}")
    items[:] = [item for item in items if item not in hosts] + hosts


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item: pytest.Item) -> Iterator[None]:
    """A test that ran the host in this process must say so (``host_in_process``), so
    that it runs after the others: every later test of the worker would make its
    participants under the host's profile."""
    from flexlink_msgs_py.runtime import fastdds

    before = fastdds.host_profile_in_force()
    result = yield
    if not before and fastdds.host_profile_in_force() and item.get_closest_marker("host_in_process") is None:
        pytest.fail("this test ran the host in its process: mark it host_in_process (tests/conftest.py)")
    return result


@pytest.fixture(autouse=True)
def _own_ros_domain(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every test's programs start in a domain of their own (a program started without
    ``--domain-id`` never meets another test's, in this run or a parallel worker). A unit
    test starts none, and takes no id: the ids of a worker's slice then come round again
    minutes apart, not seconds."""
    if request.node.get_closest_marker("unit") is not None:
        return
    from ros_harness import fresh_domain_id

    monkeypatch.setenv("ROS_DOMAIN_ID", str(fresh_domain_id()))
    # as launch.py sets for its nodes (and the tools, unless --network): a test's own
    # participants look on this host only, whichever worker ran a RosHarness first
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
