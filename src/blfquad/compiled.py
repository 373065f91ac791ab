"""The compile options of the hot path: every numba function a control step or a plant step runs.

``@hot(...)`` is ``numba.njit(cache=True, error_model="numpy", _nrt=False, ...)``. The third option is the one
that matters for speed. With numba's reference counting (NRT) on, every inlined call that takes an array pays
two atomic increments and two decrements of the array's reference count (an out-of-line ``NRT_incref`` /
``NRT_decref`` call each, kept by numba's reference-count pruning whenever the callee has a branch): about
5 ns a call: ftaqc's closed-loop step took 1,651 ns with it and takes 654 without (benchmarks/bench_nrt.py,
docs/performance.md).
A function compiled without NRT reads and writes arrays it is given, and views of them, without counting
references; it cannot allocate (numba refuses to compile an allocation there, so the mistake is loud). Hence
the rule: what runs per step is ``@hot`` and takes its scratch arrays from its caller; what allocates (the
engine's entry, ``init`` functions, the batch kernel) keeps NRT and runs once per flight.

Numba hands an unset NRT flag (like ``forceinline``) down from the caller being compiled, and caches the result
whatever the caller was, so every hot-path function sets it explicitly: the machine code never depends on which
engine compiled a shared function first.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from numba import njit

HOT: dict[str, Any] = {"cache": True, "error_model": "numpy", "_nrt": False}


def hot(**options: Any) -> Callable:
    """``numba.njit`` with :data:`HOT` and ``options`` (``inline="always"``, ``forceinline=...``) for a function
    of the hot path: cached, numpy's error model, no reference counting (the module docstring)."""
    return njit(**{**HOT, **options})


def counts_references(dispatcher: Any) -> bool:
    """Whether a numba dispatcher was declared with reference counting (NRT) on, or left it unset."""
    return dispatcher.targetoptions.get("_nrt", True) is not False
