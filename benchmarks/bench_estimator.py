"""What the flight stack's estimator costs (issue 22): the closed loop per step with ``sensor.estimator =
"kalman"`` (preset `flight-stack`) against ``difference`` (the same preset, differenced mocap: `hardware-like`'s
sensor), per controller, warm, on the compiled engine without a log. Target: kalman at most 25 % more per step.
Prints figures, asserts nothing (a benchmark, never a timed test).

Rounds interleave the two estimators and every controller, so a slow spell of the machine hits all alike; each
figure is the best of ``--repeat`` rounds.

Usage: python benchmarks/bench_estimator.py [--repeat N] [--duration S]
"""

from __future__ import annotations

import sys
import time

import numpy as np
from _machine import print_header  # benchmarks/_machine.py: the CPU and the versions

CONTROLLERS = ("pid", "fls-pid", "se3", "ftaqc", "ftaqc-lag")
ESTIMATORS = ("difference", "kalman")


def packed(controller: str, estimator: str, duration: float):
    from blfquad.scenarios.loader import build_config, controller_gains
    from blfquad.simulation.build import pack

    cfg = build_config("flight-stack", [f"duration_s={duration}", f'sensor.estimator="{estimator}"'])
    return pack(cfg, controller, controller_gains(cfg.controller, controller))


def one(p) -> float:
    """Seconds of one flight on the compiled engine, from fresh copies of the state (no log)."""
    from blfquad.simulation import engine as en

    x, f, cs = p.x0.copy(), p.f0.copy(), p.cs.copy()
    res = en.new_summary()
    log = np.zeros((0, en.L_SIZE))
    t0 = time.perf_counter()
    en.run_closed_loop(p.cid, *p.args(x, f, cs), log, res)
    return time.perf_counter() - t0


def main() -> None:
    repeat = int(sys.argv[sys.argv.index("--repeat") + 1]) if "--repeat" in sys.argv else 9
    duration = float(sys.argv[sys.argv.index("--duration") + 1]) if "--duration" in sys.argv else 20.0
    print_header()
    packs = {(c, e): packed(c, e, duration) for c in CONTROLLERS for e in ESTIMATORS}
    for p in packs.values():
        one(p)  # compile or load, and warm
    best = dict.fromkeys(packs, np.inf)
    for _ in range(repeat):
        for key, p in packs.items():
            best[key] = min(best[key], one(p))
    n = packs[(CONTROLLERS[0], ESTIMATORS[0])].n_ctrl
    print(f"flight-stack, {duration:g} s at 1 ms control = {n:,} closed-loop steps per run; best of {repeat} rounds")
    print(f"{'controller':10s} {'difference [ns/step]':>22s} {'kalman [ns/step]':>18s} {'kalman / difference':>20s}")
    for c in CONTROLLERS:
        d, k = best[(c, "difference")] / n * 1e9, best[(c, "kalman")] / n * 1e9
        print(f"{c:10s} {d:22.0f} {k:18.0f} {k / d:20.3f}   (target <= 1.25)")


if __name__ == "__main__":
    main()
