"""A user's controller, three ways, side by side: plain Python (examples/python_pd.py, on the Python closed loop),
a compiled ControllerSpec with its own numba step (examples/pd_controller.py, on its own compiled engine), and the
built-in compiled ``pid``. Control steps per second of the paper preset, warm (best of N). Prints figures and
ratios, asserts nothing.

Usage: python benchmarks/bench_controllers.py [--repeat N] [--seconds S]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples"))

import pd_controller  # noqa: E402,F401  (registers "pd")
from _machine import print_header  # noqa: E402  (benchmarks/_machine.py: the CPU and the versions)
from python_pd import PD  # noqa: E402

import blfquad  # noqa: E402


def rate(controller, seconds: float, repeat: int) -> float:
    """Best steps/s of ``repeat`` unlogged flights (the first, compiling or loading, not counted)."""
    sets = [f"duration_s={seconds}"]
    blfquad.simulate("paper", controller, sets=sets, log=False)
    best = 0.0
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = blfquad.simulate("paper", controller, sets=sets, log=False)
        best = max(best, res.samples / (time.perf_counter() - t0))
    return best


def main() -> None:
    print_header()
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=10.0)
    a = ap.parse_args()
    rows = [
        ("Python (examples/python_pd.py:PD)", rate(PD(), min(a.seconds, 5.0), a.repeat)),
        ("njit ControllerSpec (examples/pd_controller.py:SPEC)", rate("pd", a.seconds, a.repeat)),
        ("compiled pid (built-in)", rate("pid", a.seconds, a.repeat)),
    ]
    pid = rows[-1][1]
    print(f"control steps per second, paper preset, warm, best of {a.repeat} (whole simulate call, unlogged):")
    for name, r in rows:
        print(f"  {name:55s} {r:12,.0f}   {r / pid:6.3f} x pid")


if __name__ == "__main__":
    main()
