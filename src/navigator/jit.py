"""Compiling the few inherently sequential or per-pixel loops with numba, typed for mypy.

The planner's alley logic is inherently sequential (segments merge, runs grow sector by
sector); in CPython each of its ~100 iterations costs more than the whole numpy work of a
cycle. The segmentation's tests are one pass over the pixels instead of some twenty
whole-plane OpenCV calls. numba compiles these loops to machine code once (and caches the
result on disk), so they stay readable loops that run in microseconds.
``NAVIGATOR_NO_JIT=1`` runs them as plain Python, for debugging: results are the same, but
the per-pixel passes are then very slow.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import TypeVar, cast

F = TypeVar("F", bound=Callable[..., object])


def compiled(function: F) -> F:
    """``numba.njit(cache=True)`` that keeps the function's type for mypy."""
    if os.environ.get("NAVIGATOR_NO_JIT") == "1":
        return function
    import numba  # noqa: PLC0415 -- imported only when compiling

    return cast("F", numba.njit(cache=True, nogil=True)(function))
