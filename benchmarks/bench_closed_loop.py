"""Closed-loop speed: control steps per second of one run of the paper preset, warm and cold, per controller,
and the plant-only floor (RK4 of eq. 1 with held rotor forces, no controller). Prints figures, asserts nothing.

Cold start, per controller, each in its own empty numba cache folder (NUMBA_CACHE_DIR): the wall time of a first
``blfquad run paper --controller C --set duration_s=1`` (compiles that controller's engine), of a second one (the
warm start: loads it from the cache), and, in a third process, the import and the first ``simulate`` alone.

Usage: python benchmarks/bench_closed_loop.py [--repeat N] [--cold pid,ftaqc,...|none]
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from _machine import print_header  # benchmarks/_machine.py: the CPU and the versions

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


def cli_run(controller: str, cache_dir: str, out_dir: str) -> tuple[float, str]:
    """(wall s, stderr) of ``blfquad run paper --controller C --set duration_s=1`` in a fresh process."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    cmd = [sys.executable, "-m", "blfquad", "run", "paper", "--controller", controller, "--set", "duration_s=1"]
    t0 = time.perf_counter()
    proc = subprocess.run([*cmd, "--out", out_dir], env=env, capture_output=True, text=True, check=True)
    return time.perf_counter() - t0, proc.stderr


NUMBA_FLOOR = """
import numpy as np
from numba import njit


@njit(cache=True)
def f(x):
    return x + 1.0
"""


def numba_floor(repeat: int = 5) -> float:
    """The least a warm start can cost with numba here: a fresh Python process that imports numba and calls one
    cached trivial function (numba's import and its first-call initialisation), best of ``repeat``, wall s."""
    best = np.inf
    with tempfile.TemporaryDirectory() as tmp:
        with open(os.path.join(tmp, "floor_mod.py"), "w") as fh:
            fh.write(NUMBA_FLOOR)
        code = f"import sys; sys.path.insert(0, {tmp!r}); import floor_mod; floor_mod.f(1.0)"
        env = dict(os.environ, NUMBA_CACHE_DIR=tmp)
        subprocess.run([sys.executable, "-c", code], env=env, check=True)  # compiles and caches
        for _ in range(repeat):
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-c", code], env=env, check=True)
            best = min(best, time.perf_counter() - t0)
    return best


def cold_starts(controllers: list[str]) -> None:
    """Each controller in its own empty cache folder: a cold run, a warm run, then import + simulate alone."""
    print(f"the warm-start floor: python + import numba + one cached numba call, best of 5: {numba_floor():.2f} s")
    print("cold start, each controller in its own empty cache (blfquad run paper --set duration_s=1, wall):")
    for c in controllers:
        with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
            first, said = cli_run(c, cache, out)
            warm_runs = [cli_run(c, cache, out) for _ in range(3)]  # the warm start: best of 3
            second, quiet = min(warm_runs)
            imp, fly = cold(c, cache)
        line = next((ln for ln in said.splitlines() if "compiling" in ln), "(no compile line)")
        print(f"  {c:9s} cold {first:6.1f} s | warm (best of 3) {second:5.2f} s (import {imp:.2f} s + first 60-s "
              f"simulate {fly:.2f} s in a third process) | stderr: {line}"
              + ("" if not quiet.strip() else " | warm stderr!"))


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


def main() -> None:
    repeat = int(sys.argv[sys.argv.index("--repeat") + 1]) if "--repeat" in sys.argv else 15
    names = sys.argv[sys.argv.index("--cold") + 1] if "--cold" in sys.argv else "pid,ftaqc,fls-pid,se3,ftaqc-lag"
    cold_controllers = [] if names == "none" else names.split(",")
    print_header()
    print("paper preset, 60 s at 1 ms control = 60,000 closed-loop steps per run")
    if cold_controllers:
        cold_starts(cold_controllers)
    floor, rates = interleaved(("pid", "fls-pid", "se3", "ftaqc", "ftaqc-lag"), repeat)
    print(f"warm, best of {repeat} rounds, each round the plant-only loop and every controller in turn (so a slow "
          "spell of the machine hits all alike)")
    print(f"plant-only loop (RK4, eq. 1, no controller): {floor:,.0f} steps/s")
    for c, rate in rates.items():
        print(f"{c:9s} warm {rate:12,.0f} steps/s ({floor / rate:4.1f}x the plant-only time)")
    ratio = rates["ftaqc-lag"] / rates["ftaqc"]
    print(f"ftaqc-lag / ftaqc: {ratio:.2f} of ftaqc's steps per second (target >= 2/3)")
    print(f"targets: ftaqc >= 1,000,000 steps/s ({rates['ftaqc']:,.0f}); within 3x of the plant-only loop "
          f"({floor / rates['ftaqc']:.2f}x)")


def interleaved(controllers: tuple[str, ...], repeat: int) -> tuple[float, dict[str, float]]:
    """(plant-only steps/s, {controller: steps/s}), each the best of ``repeat`` rounds; a round flies the
    plant-only loop and then each controller once (the engine's own wall time, Result.wall_time_s)."""
    import blfquad

    for c in controllers:
        blfquad.simulate("paper", c, log=False, sets=["duration_s=1"])
    plant_only(10, 1)
    floor = 0.0
    rates = dict.fromkeys(controllers, 0.0)
    for _ in range(repeat):
        floor = max(floor, plant_only(60000, 1))
        for c in controllers:
            r = blfquad.simulate("paper", c, log=False)
            rates[c] = max(rates[c], r.samples / r.wall_time_s)
    return floor, rates


if __name__ == "__main__":
    main()
