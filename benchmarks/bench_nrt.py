"""What numba's reference counting costs the hot path (issue 14; blfquad/compiled.py): the same code compiled twice,
each in a fresh process with its own empty numba cache, once as it is (``@hot``: ``_nrt=False``) and once with
reference counting switched back on (``HOT["_nrt"] = True`` before blfquad is imported). Prints ns per closed-loop
step of the paper preset (60 s at 1 ms, unlogged, best of N) for the plant-only loop, pid and ftaqc, and the
ratios. Asserts nothing. Takes a few minutes (two cold compiles).

Usage: python benchmarks/bench_nrt.py [--repeat N]
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile

from _machine import print_header  # benchmarks/_machine.py: the CPU and the versions

CHILD = r"""
import importlib.util, json, sys, time
from pathlib import Path

nrt = sys.argv[1] == "on"
repeat = int(sys.argv[2])
src = Path(sys.argv[3])
spec = importlib.util.spec_from_file_location("blfquad.compiled", src / "blfquad" / "compiled.py")
mod = importlib.util.module_from_spec(spec)
spec.loader.exec_module(mod)
mod.HOT["_nrt"] = nrt  # before any blfquad module is decorated
sys.modules["blfquad.compiled"] = mod
import blfquad
sys.path.insert(0, "benchmarks")
from bench_closed_loop import plant_only

out = {}
for c in ("pid", "ftaqc"):
    blfquad.simulate("paper", c, log=False, sets=["duration_s=1"])
plant_only(10, 1)
best = {"plant-only": 1e9, "pid": 1e9, "ftaqc": 1e9}
for _ in range(repeat):
    best["plant-only"] = min(best["plant-only"], 1e9 / plant_only(60000, 1))
    for c in ("pid", "ftaqc"):
        r = blfquad.simulate("paper", c, log=False)
        best[c] = min(best[c], r.wall_time_s / r.samples * 1e9)
print(json.dumps(best))
"""


def child(nrt: str, repeat: int) -> dict[str, float]:
    src = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src")
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)  # the cache does not key on the flag: each its own, empty
        out = subprocess.run(
            [sys.executable, "-c", CHILD, nrt, str(repeat), src], env=env, capture_output=True, text=True, check=True
        )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    print_header()
    repeat = int(sys.argv[sys.argv.index("--repeat") + 1]) if "--repeat" in sys.argv else 9
    on = child("on", repeat)
    off = child("off", repeat)
    print(f"paper preset, 60 s at 1 ms, unlogged, best of {repeat}; ns per closed-loop step")
    print(f"  {'':12s} {'NRT on':>10s} {'@hot (off)':>11s} {'ratio':>7s}")
    for k in ("plant-only", "pid", "ftaqc"):
        print(f"  {k:12s} {on[k]:10.0f} {off[k]:11.0f} {on[k] / off[k]:6.2f}x")
    print(f"  ftaqc / plant-only: {on['ftaqc'] / on['plant-only']:.2f}x with NRT, "
          f"{off['ftaqc'] / off['plant-only']:.2f}x without")


if __name__ == "__main__":
    main()
