"""Fixtures of the integration tests (see ros_harness.py)."""

from collections.abc import Iterator

import pytest
from ros_harness import RosHarness


@pytest.fixture
def ros() -> Iterator[RosHarness]:
    harness = RosHarness()
    try:
        yield harness
    finally:
        harness.close()
