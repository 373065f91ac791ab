"""What a warm start is made of: the wall time of fresh Python processes that stop at each stage of
``blfquad run paper --set duration_s=0.001`` (the engine's cache warm), best and median of N. The stages the
project cannot shorten (Python, numpy, numba's import and its first call, which imports scipy.linalg to look for
BLAS) bound the warm start from below. Prints figures, asserts nothing (docs/performance.md quotes them).

Usage: python benchmarks/bench_start.py [--repeat N]
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _machine import print_header  # benchmarks/_machine.py: the CPU and the versions

TRIVIAL = "from numba import njit\n\n@njit(cache=True)\ndef one(x):\n    return x + 1.0\n"


def stages(folder: Path) -> list[tuple[str, list[str]]]:
    """(name, command) of each stage, each a fresh process that does what the one before does and more."""
    py = sys.executable
    o = str(folder / "out")
    return [
        ("python itself", [py, "-c", "pass"]),
        ("import numpy", [py, "-c", "import numpy"]),
        ("import numba", [py, "-c", "import numba"]),
        ("numba's first call (a cached trivial function)", [py, "-c", "import trivial; trivial.one(1.0)"]),
        ("scipy.linalg alone (what that first call imports)", [py, "-c", "import scipy.linalg"]),
        ("import blfquad.cli", [py, "-c", "import blfquad.cli"]),
        ("blfquad run paper, 1 sample", [py, "-m", "blfquad", "run", "paper", "--set", "duration_s=1e-3", "--out", o]),
    ]


def wall(cmd: list[str], cwd: Path) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=cwd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main() -> None:
    repeat = int(sys.argv[sys.argv.index("--repeat") + 1]) if "--repeat" in sys.argv else 7
    print_header()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        (folder / "trivial.py").write_text(TRIVIAL)
        runs = stages(folder)
        for _, cmd in runs:  # compile the trivial function, warm blfquad's engine cache and the disk cache
            wall(cmd, folder)
        times: dict[str, list[float]] = {name: [] for name, _ in runs}
        for _ in range(repeat):  # the stages interleaved, so a slow minute of the machine hits them all
            for name, cmd in runs:
                times[name].append(wall(cmd, folder))
    print(f"\nwall time of a fresh process, {repeat} runs each (seconds)\n")
    print("| stage | best | median |\n|---|---:|---:|")
    for name, _ in runs:
        print(f"| {name} | {min(times[name]):.3f} | {statistics.median(times[name]):.3f} |")
    floor = statistics.median(times["numba's first call (a cached trivial function)"])
    run = statistics.median(times["blfquad run paper, 1 sample"])
    print(f"\nnumba's floor (import and first call): {floor:.3f} s; blfquad run: {run:.3f} s; "
          f"blfquad's own share: {run - floor:.3f} s ({(run - floor) / run:.0%})")


if __name__ == "__main__":
    main()
