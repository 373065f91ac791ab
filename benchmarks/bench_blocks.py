"""What each block of ftaqc's control step costs, by switching it off (issue 14: profile the hot path by block),
and what the transcendental functions it calls cost on this CPU (the floor under the arithmetic).

Each row flies the paper preset (60 s, 1 ms control, unlogged) with one ingredient off, through the same
compiled ftaqc engine (every switch is a runtime flag in the packed parameters, so the machine code is the
same), and prints ns per control step and the difference to the full step. The variants fly in rounds (each
round every variant once; the best of the rounds is kept), so a slow spell of a shared machine hits all alike.
The plant-only loop and the pid controller frame it. A block's cost is the difference; switching a block off
also changes the trajectory a little, which changes the work of the others (for example the quantizer's slow
path), so the differences are estimates, not an exact decomposition. Prints figures, asserts nothing.

Usage: python benchmarks/bench_blocks.py [--repeat N]
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np
from _machine import print_header  # benchmarks/_machine.py: the CPU and the versions
from numba import njit

import blfquad

VARIANTS = [
    ("ftaqc, full step", "ftaqc", []),
    ("  RBF off (eqs. 28, 32)", "ftaqc", ["controller.rbf=false"]),
    ("  compensation off (eqs. 20, 25, 33)", "ftaqc", ["controller.compensation=false"]),
    ("  quantizer off (eqs. 4-5)", "ftaqc", ["quantizer.enabled=false"]),
    ("  barrier boundaries fixed (no eq. 8 adjustment)", "ftaqc", ["boundary.adapt=false"]),
    ("  disturbance off (the plant's d(t))", "ftaqc", ['disturbance.kind="none"']),
    ("pid (the common pipeline with a light law)", "pid", []),
]

# the transcendental calls of one control step, counted in the code (docs/performance.md lists where)
CALLS_FTAQC = {"exp": 12, "atan": 2, "cos": 5, "sin": 3, "sqrt": 6}  # RBF, extraction (eqs. 49-51), reference, eq. 37
CALLS_PLANT = {"sin": 18, "cos": 18, "sqrt": 4}  # RK4: 4 x 6 of the attitude, 3 x 4 of the disturbance; rotor speeds


@njit(error_model="numpy", _nrt=False)
def _calls(kind: int, n: int) -> float:
    """n independent calls of one function on varied arguments in [-2, 2] (their mean throughput)."""
    acc = 0.0
    x = -2.0
    for _ in range(n):
        x += 0.6180339887498949  # a sawtooth over [-2, 2): varied arguments, no dependence between the calls
        if x >= 2.0:
            x -= 4.0
        if kind == 0:
            acc += math.exp(x)
        elif kind == 1:
            acc += math.sin(x)
        elif kind == 2:
            acc += math.cos(x)
        elif kind == 3:
            acc += math.atan(x)
        elif kind == 4:
            acc += math.sqrt(x + 2.0)
        else:
            acc += x
    return acc


def call_costs(repeat: int) -> dict[str, float]:
    """ns per call of exp, sin, cos, atan and sqrt, less the loop's own cost, best of ``repeat``."""
    names = ["exp", "sin", "cos", "atan", "sqrt", "loop"]
    n = 2_000_000
    for kind in range(6):
        _calls(kind, 10)
    best = dict.fromkeys(names, np.inf)
    for _ in range(repeat):
        for kind, name in enumerate(names):
            t0 = time.perf_counter()
            _calls(kind, n)
            best[name] = min(best[name], (time.perf_counter() - t0) / n * 1e9)
    return {k: max(v - best["loop"], 0.0) for k, v in best.items() if k != "loop"}


def main() -> None:
    print_header()
    repeat = int(sys.argv[sys.argv.index("--repeat") + 1]) if "--repeat" in sys.argv else 9
    sys.path.insert(0, "benchmarks")
    from bench_closed_loop import plant_only

    for _, controller, sets in VARIANTS:
        blfquad.simulate("paper", controller, sets=["duration_s=1", *sets], log=False)
    floor = 0.0
    best = {label: np.inf for label, _, _ in VARIANTS}
    for _ in range(repeat):
        floor = max(floor, plant_only(60000, 1))
        for label, controller, sets in VARIANTS:
            r = blfquad.simulate("paper", controller, sets=sets, log=False)
            best[label] = min(best[label], r.wall_time_s / r.samples * 1e9)
    floor_ns = 1e9 / floor
    full = best[VARIANTS[0][0]]
    print(f"paper preset, 60 s at 1 ms, unlogged, best of {repeat} rounds; ns per control step (the engine's time)")
    print(f"  {'plant-only loop (RK4 of eq. 1 with the paper disturbance)':58s} {floor_ns:8.0f}")
    for label, _, _ in VARIANTS:
        ns = best[label]
        diff = "" if label == VARIANTS[0][0] else f"   {full - ns:+8.0f} ns for the block"
        print(f"  {label:58s} {ns:8.0f}{diff}")
    print(f"  controller and bookkeeping, full ftaqc step minus the plant: {full - floor_ns:.0f} ns; "
          f"the full step is {full / floor_ns:.2f}x the plant-only loop")
    cost = call_costs(repeat)
    print("transcendental functions here (ns per call, throughput, less the loop): "
          + ", ".join(f"{k} {v:.1f}" for k, v in cost.items()))
    for what, calls in (("ftaqc's control step", CALLS_FTAQC), ("the plant's RK4 step", CALLS_PLANT)):
        ns = sum(cost[k] * n for k, n in calls.items())
        text = ", ".join(f"{n} {k}" for k, n in calls.items())
        print(f"  {what}: {text}: {ns:.0f} ns of calls alone")


if __name__ == "__main__":
    main()
