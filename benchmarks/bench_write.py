"""Writing one flight's files: seconds and bytes of ``Result.write`` for a 60-s flight of the paper preset (ftaqc,
1 ms control: 60,000 rows x 83 columns), per trajectory format, and ``Result.load`` back. Prints figures, asserts
nothing (the targets of the Parquet default: under 1 s and under 30 MB).

Usage: python benchmarks/bench_write.py [--repeat N]
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from _machine import print_header  # benchmarks/_machine.py: the CPU and the versions


def main() -> None:
    repeat = int(sys.argv[sys.argv.index("--repeat") + 1]) if "--repeat" in sys.argv else 3
    import numpy as np

    import blfquad
    from blfquad.simulation.result import TRAJECTORY_FILES, Result

    print_header()
    res = blfquad.simulate("paper", "ftaqc", sets=["duration_s=60"])
    print(f"paper / ftaqc, 60 s: {res.samples:,} rows x {res.log.shape[1]} columns "
          f"({res.samples * res.log.shape[1] * 8 / 1e6:.1f} MB of float64)")
    with tempfile.TemporaryDirectory() as tmp:
        for fmt in ("parquet", "csv", "npz"):
            out = Path(tmp) / fmt
            best = float("inf")
            for _ in range(repeat if fmt != "csv" else 1):  # CSV: seconds a write, once is enough
                t0 = time.perf_counter()
                res.write(out, format=fmt)
                best = min(best, time.perf_counter() - t0)
            size = (out / TRAJECTORY_FILES[fmt]).stat().st_size
            t0 = time.perf_counter()
            back = Result.load(out)
            load_s = time.perf_counter() - t0
            assert np.array_equal(back.log, res.log[: res.samples], equal_nan=True)
            print(f"{fmt:8s} write {best:6.3f} s (result.json included, fsynced), {TRAJECTORY_FILES[fmt]} "
                  f"{size / 1e6:6.1f} MB; load {load_s:.3f} s")
        out = Path(tmp) / "every10"
        t0 = time.perf_counter()
        res.write(out, log_every=10)
        print(f"parquet --log-every 10: write {time.perf_counter() - t0:.3f} s, "
              f"{(out / TRAJECTORY_FILES['parquet']).stat().st_size / 1e6:.1f} MB")


if __name__ == "__main__":
    main()
