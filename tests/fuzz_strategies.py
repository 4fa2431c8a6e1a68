"""Hypothesis strategies for the fuzz tests of every reader of outside input: the CDR
decoders, the bag reader, the experiment and robot loaders (docs/testing.md, "Fuzzing").

Every fuzz test runs under :data:`FUZZ`: a bounded number of examples, drawn the same way
every run (``derandomize``), no example database left behind, no deadline (a loaded CI
worker is slow, never wrong).
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

__all__ = ["FUZZ", "WEIRD_VALUES", "mutated", "mutated_document"]

FUZZ = settings(
    max_examples=150,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)

#: values a hand-edited file may hold where a number, a name or a list belongs
WEIRD_VALUES: st.SearchStrategy[Any] = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([1e-300, 1e300, 1e308, -1e-300, 0.0, -0.0, 2.0e0, 5e-324, 200, 10**6]),
    st.text(max_size=12),
    st.sampled_from(["abc", "2.0e0", "1e400", "nan", "", " ", "\x00", "[1, 2"]),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=4),
    st.lists(st.integers(min_value=-5, max_value=300), max_size=4),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=3),
)


def mutated(data: bytes) -> st.SearchStrategy[bytes]:
    """``data`` truncated; with bytes overwritten; with a 4-byte count (a CDR length, a
    record size) set to 0, 1, 2¹⁶ or near 2³²; with random bytes spliced in; or random
    bytes alone."""
    n = len(data)
    if n == 0:
        return st.binary(max_size=64)

    def overwrite(edits: list[tuple[int, int]]) -> bytes:
        out = bytearray(data)
        for at, value in edits:
            out[at % n] = value
        return bytes(out)

    def count(args: tuple[int, int]) -> bytes:
        at, value = args
        out = bytearray(data)
        at = (at - at % 4) % max(n - 3, 1)
        out[at : at + 4] = value.to_bytes(4, "little")
        return bytes(out)

    return st.one_of(
        st.integers(0, n - 1).map(lambda k: data[:k]),
        st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, 255)), min_size=1, max_size=8).map(
            overwrite
        ),
        st.tuples(st.integers(0, n - 1), st.sampled_from([0, 1, 2**16, 2**31 - 1, 2**32 - 1])).map(count),
        st.tuples(st.integers(0, n), st.binary(min_size=1, max_size=64)).map(
            lambda a: data[: a[0]] + a[1] + data[a[0] :]
        ),
        st.binary(max_size=256),
    )


def _paths(node: Any, prefix: tuple[Any, ...] = ()) -> Iterator[tuple[Any, ...]]:
    """Every key path of a YAML document (mapping keys and list indices)."""
    if isinstance(node, dict):
        for key, value in node.items():
            yield (*prefix, key)
            yield from _paths(value, (*prefix, key))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield (*prefix, i)
            yield from _paths(value, (*prefix, i))


def _replaced(doc: Any, path: tuple[Any, ...], value: Any, how: str) -> Any:
    if not path:
        return value
    head, rest = path[0], path[1:]
    if isinstance(doc, dict):
        out: Any = dict(doc)
    else:
        out = list(doc)
    if rest:
        out[head] = _replaced(out[head], rest, value, how)
    elif how == "delete":
        del out[head]
    elif how == "add" and isinstance(out, dict):
        out[f"{head}_typo"] = value
    else:
        out[head] = value
    return out


def mutated_document(doc: Any) -> st.SearchStrategy[Any]:
    """``doc`` (a loaded YAML document) with one key path given a weird value, deleted,
    or beside a misspelt twin."""
    paths = list(_paths(doc))
    return st.builds(
        _replaced,
        st.just(doc),
        st.sampled_from(paths),
        WEIRD_VALUES,
        st.sampled_from(["replace", "replace", "delete", "add"]),
    )
