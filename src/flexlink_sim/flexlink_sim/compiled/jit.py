"""How the core's kernels are compiled: numba, ``cache=True``, and one error class.

Every kernel is ``@njit``: compiled to machine code on first call and cached on disk
(``__pycache__`` beside the module), so a node's start-up loads it instead of compiling
again. Callers compile at configure time (a warm-up call), never on a control step.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast, overload

from flexlink_msgs_py.errors import ConfigurationError

__all__ = ["KernelCompileError", "njit"]

F = TypeVar("F", bound=Callable[..., Any])


class KernelCompileError(ConfigurationError):
    """A compiled kernel could not be built or loaded."""

    def __init__(self, detail: str):
        super().__init__(
            "numba could not compile flexlink's kernels: "
            f"{detail}. Reinstall the pinned numba and llvmlite (scripts/setup_env.sh); if the "
            "cache is stale, delete the __pycache__ directories under src/flexlink_sim and "
            "src/flexlink_estimation"
        )


@overload
def njit(fn: F) -> F: ...
@overload
def njit(fn: None = None, **options: Any) -> Callable[[F], F]: ...
def njit(fn: F | None = None, **options: Any) -> Any:
    """``numba.njit(cache=True, **options)``, as ``@njit`` or ``@njit(**options)``; numba is
    imported here, on first use."""
    import numba

    def wrap(f: F) -> F:
        return cast(F, numba.njit(cache=True, **options)(f))

    return wrap if fn is None else wrap(fn)
