"""Batch speed: drone-steps per second of ``blfquad batch`` at N = 1, 100 and 10,000 runs of a short flight (the
paper preset, 2 s at 1 ms control = 2,000 control steps a run, ``ftaqc``, plant mass and disturbance scale drawn
per run), beside one warm single run; peak memory per N. Prints figures and ratios, asserts nothing.

Each N runs in a fresh process (so its peak memory is its own), after a warm-up batch that loads the compiled
code, and the figure is left out (it is not part of the flying).

Usage: python benchmarks/bench_batch.py [--sizes 1,100,10000] [--workers W] [--scaling]
    --scaling  also fly the largest N on one thread, for the parallel speed-up
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile

from _machine import print_header  # benchmarks/_machine.py: the CPU and the versions

CHILD = r"""
import json, resource, sys, tempfile, time
import blfquad
from blfquad.simulation.batch import make_spec, run_batch

n, workers = int(sys.argv[1]), (int(sys.argv[2]) or None)
vary = ["plant.mass=uniform:1.1:1.3", "disturbance.scale=uniform:0.5:1.5"]
sets = ["duration_s=2"]
with tempfile.TemporaryDirectory() as tmp:
    run_batch(make_spec("paper", "ftaqc", 4, vary, sets, seed=1), tmp + "/warm", workers=workers, figure=False)
    one = blfquad.simulate("paper", "ftaqc", sets=sets, log=False)
    single = min(blfquad.simulate("paper", "ftaqc", sets=sets, log=False).wall_time_s for _ in range(5))
    t0 = time.perf_counter()
    s = run_batch(make_spec("paper", "ftaqc", n, vary, sets, seed=2), tmp + "/b", workers=workers, figure=False)
    wall = time.perf_counter() - t0
rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps({"n": n, "summary": s, "wall": wall, "rss_mb": rss, "single": one.samples / single}))
"""


def measure(n: int, workers: int) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", CHILD, str(n), str(workers)], capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def parallel_calibration(threads: int) -> float:
    """Speed-up of an embarrassingly parallel numba loop (no memory traffic) on ``threads`` against one: what
    this machine gives at best (a shared VM's cores may give less than their count)."""
    import time

    import numba
    import numpy as np

    @numba.njit(parallel=True)
    def work(n: int, out: np.ndarray) -> None:
        for i in numba.prange(out.size):
            s = 0.0
            for k in range(n):
                s += np.sin(k * 1e-3 + i)
            out[i] = s

    out = np.zeros(64)
    work(10, out)
    best = {}
    for w in (1, threads) * 3:
        numba.set_num_threads(w)
        t0 = time.perf_counter()
        work(1_000_000, out)
        best[w] = min(best.get(w, np.inf), time.perf_counter() - t0)
    numba.set_num_threads(threads)
    return best[1] / best[threads]


def main() -> None:
    args = sys.argv[1:]
    sizes = [int(v) for v in (args[args.index("--sizes") + 1] if "--sizes" in args else "1,100,10000").split(",")]
    workers = int(args[args.index("--workers") + 1]) if "--workers" in args else 0
    import numba

    cores = numba.config.NUMBA_NUM_THREADS
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print_header()
    print(f"load average before: {load:.2f}")
    cal = parallel_calibration(workers or cores)
    print(f"a pure-compute parallel numba loop runs {cal:.2f}x faster on {workers or cores} threads than on 1 here")
    print(f"batch of the paper preset, 2 s at 1 ms control (2,000 steps a run), ftaqc, threads: {workers or cores}")
    print(f"{'N':>7} {'drone-steps/s':>14} {'wall s':>8} {'pack s':>7} {'fly s':>7} {'peak MB':>8} {'vs 1 run':>9}")
    rows = []
    for n in sizes:
        r = measure(n, workers)
        s = r["summary"]
        e = s["execution"]
        rate = s["drone_steps_per_s"]
        rows.append(r)
        print(
            f"{n:>7,} {rate:>14,.0f} {s['wall_time_s']:>8.2f} {e['pack_s']:>7.2f} {e['fly_s']:>7.2f} "
            f"{r['rss_mb']:>8.0f} {rate / r['single']:>8.2f}x"
        )
    big = rows[-1]
    print(
        f"one warm run (simulate, 1 core): {big['single']:,.0f} steps/s; batch at N = {big['n']:,} is "
        f"{big['summary']['drone_steps_per_s'] / big['single']:.2f}x that on {workers or cores} threads; "
        f"packing is {big['summary']['execution']['pack_s'] / max(big['summary']['wall_time_s'], 1e-9):.0%} "
        "of the wall time (it overlaps the flying in a helper thread)"
    )
    print(f"target: 2,000,000 drone-steps/s at N = 10,000 over 2 cores, under 1 GB (peak here {big['rss_mb']:.0f} MB)")
    if "--scaling" in args:
        r1 = measure(big["n"], 1)
        one, many = r1["summary"]["drone_steps_per_s"], big["summary"]["drone_steps_per_s"]
        print(f"N = {big['n']:,} on 1 thread: {one:,.0f} drone-steps/s; speed-up: {many / one:.2f}x")
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False, prefix="bench_batch_") as fh:
        json.dump(rows, fh, indent=1)
        print(f"raw figures: {fh.name}")


if __name__ == "__main__":
    main()
