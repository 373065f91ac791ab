"""Closed-loop speed: control steps per second of one run of the paper preset, warm and cold, per controller,
and the plant-only floor (RK4 of eq. 1 with held rotor forces, no controller). Prints figures, asserts nothing.

Usage: python benchmarks/bench_closed_loop.py [--repeat N]
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import tempfile
import time

import numpy as np

COLD = """
import time, sys
t0 = time.perf_counter()
import blfquad
t1 = time.perf_counter()
r = blfquad.simulate("paper", sys.argv[1], log=False)
t2 = time.perf_counter()
print(t1 - t0, t2 - t1, r.samples)
"""


def cold(controller: str, cache_dir: str) -> tuple[float, float]:
    """(import s, first simulate s incl. compile) in a fresh process with the given numba cache folder."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run([sys.executable, "-c", COLD, controller], env=env, capture_output=True, text=True, check=True)
    imp, first, _ = out.stdout.split()
    return float(imp), float(first)


def plant_only(n: int, repeat: int) -> float:
    """Control steps per second of the plant alone (advance_plant, 1 RK4 step per control step)."""
    from blfquad.plant.dynamics import N_STATE
    from blfquad.plant.params import Vehicle
    from blfquad.scenarios.disturbance import pack_disturbance
    from blfquad.simulation.engine import plant_loop

    v = Vehicle()
    pp, dp = v.pack(), pack_disturbance("paper")
    f = np.full(4, v.hover_thrust_per_rotor)
    x = np.zeros(N_STATE)
    plant_loop(x, f, 10, 1, 1e-3, pp, dp)
    best = np.inf
    for _ in range(repeat):
        x = np.zeros(N_STATE)
        t0 = time.perf_counter()
        plant_loop(x, f, n, 1, 1e-3, pp, dp)
        best = min(best, time.perf_counter() - t0)
    return n / best


def warm(controller: str, repeat: int) -> tuple[float, int]:
    import blfquad

    blfquad.simulate("paper", controller, log=False, sets=["duration_s=1"])
    best, n = np.inf, 0
    for _ in range(repeat):
        r = blfquad.simulate("paper", controller, log=False)
        best = min(best, r.wall_time_s)
        n = r.samples
    return n / best, n


def main() -> None:
    repeat = int(sys.argv[sys.argv.index("--repeat") + 1]) if "--repeat" in sys.argv else 5
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}, numpy {np.__version__}")
    import numba

    print(f"numba {numba.__version__}; paper preset, 60 s at 1 ms control = 60,000 closed-loop steps per run")
    floor = plant_only(60000, repeat)
    print(f"plant-only loop (RK4, eq. 1, no controller): {floor:,.0f} steps/s")
    with tempfile.TemporaryDirectory() as cache:
        imp, first_cold = cold("ftaqc", cache)
        print(f"cold: first run with an empty cache {first_cold:.2f} s (numba compiles the whole engine, every "
              f"controller, once), import {imp:.2f} s")
        rates = {}
        for c in ("pid", "fls-pid", "se3", "ftaqc", "ftaqc-lag"):
            _, first_cached = cold(c, cache)
            rate, n = warm(c, repeat)
            rates[c] = rate
            print(f"{c:9s} warm {rate:12,.0f} steps/s ({floor / rate:4.1f}x the plant-only time) | "
                  f"first run in a new process with the cache {first_cached:5.2f} s")
        ratio = rates["ftaqc-lag"] / rates["ftaqc"]
        print(f"ftaqc-lag / ftaqc: {ratio:.2f} of ftaqc's steps per second (target >= 2/3)")

if __name__ == "__main__":
    main()
