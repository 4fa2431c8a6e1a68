"""Joint, mode, gauge and state names of the flexlink interface (docs/interface.md)."""

from __future__ import annotations

from collections.abc import Sequence

__all__ = [
    "coordinate_names",
    "gauge_names",
    "joint_names",
    "mode_names",
    "state_names",
]


def joint_names(n_links: int) -> list[str]:
    """``joint1 … jointn``."""
    return [f"joint{i + 1}" for i in range(n_links)]


def mode_names(modes_per_link: Sequence[int]) -> list[str]:
    """``link{i}_mode{j}`` in the order of q: link 1's modes first."""
    return [f"link{i + 1}_mode{j + 1}" for i, m in enumerate(modes_per_link) for j in range(m)]


def coordinate_names(modes_per_link: Sequence[int]) -> list[str]:
    """All generalised coordinates q = [θ, v]: joints, then modes."""
    return joint_names(len(modes_per_link)) + mode_names(modes_per_link)


def gauge_names(gauge_links: Sequence[int]) -> list[str]:
    """``link{i}_gauge{k}`` for gauges on the given links (0-based), numbered per link from 1."""
    count: dict[int, int] = {}
    names = []
    for link in gauge_links:
        count[link] = count.get(link, 0) + 1
        names.append(f"link{link + 1}_gauge{count[link]}")
    return names


def state_names(modes_per_link: Sequence[int]) -> list[str]:
    """Labels of the state x = [q, q̇] (the covariance layout): coordinates, then ``*_rate``."""
    q = coordinate_names(modes_per_link)
    return q + [f"{name}_rate" for name in q]
