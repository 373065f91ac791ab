"""The logged single run: ``blfquad run paper --set duration_s=600`` (ftaqc, 600,000 control samples, the full log
of engine.L_SIZE columns, trajectory.parquet), flown the ways the code can fly it, each in a fresh process.
Prints figures and ratios, asserts nothing.

Ways (each round flies every way once, in turn; the figures are the best round of each, the machine being
shared):

- ``nolog``: the engine alone, ``simulate(..., log=False)``: the bound of any logged rate;
- ``memory``: the in-memory log (``simulate`` then ``Result.write``: one row per sample in memory, the file
  encoded at the end): what ``blfquad run`` did before it streamed;
- ``stream``: streamed in spans (simulation/streaming.py), each span's rows encoded before the next flies
  (``blfquad run``'s way);
- ``cli``: ``blfquad run paper --set duration_s=600 --out DIR`` itself (its "flight X s, total Y s").

Per way: steps/s of flight time (the engine's own time), the whole process (start to exit, wall) and its peak
memory (the child's maxrss, os.wait4).

Usage: python benchmarks/bench_logged.py [--repeat N] [--duration S] [--chunk ROWS] [--ways a,b,...]
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
import time

from _machine import print_header  # benchmarks/_machine.py: the CPU and the versions

CHILD = """
import sys, time
from pathlib import Path
way, duration, out, chunk = sys.argv[1], sys.argv[2], Path(sys.argv[3]), int(sys.argv[4])
import blfquad
from blfquad.simulation.runner import resolve
sets = [f"duration_s={duration}"]
if way == "nolog":
    r = blfquad.simulate("paper", "ftaqc", sets=sets, log=False)
elif way == "memory":
    r = blfquad.simulate("paper", "ftaqc", sets=sets)
    r.write(out)
else:
    from blfquad.simulation.streaming import fly_streamed
    cfg, gains = resolve("paper", "ftaqc", sets, None)
    r, st = fly_streamed(cfg, "ftaqc", gains, out, chunk=chunk)
    r.write(out, streamed=st)
    st.discard()
print("flight", r.wall_time_s, r.samples)
"""

WAYS = ("nolog", "memory", "stream", "cli")


def _popen_with_rusage() -> None:
    """Make subprocess reap its children with os.wait4 so that each one's own rusage (maxrss) is kept."""

    def try_wait(self, wait_flags):  # noqa: ANN001, ANN202 (subprocess's private hook)
        pid, sts, usage = os.wait4(self.pid, wait_flags)
        if pid == self.pid:
            self.rusage = usage
        return pid, sts

    subprocess.Popen._try_wait = try_wait  # type: ignore[method-assign]


def main() -> None:
    args = sys.argv[1:]

    def opt(name: str, default: str) -> str:
        return args[args.index(name) + 1] if name in args else default

    repeat, duration, chunk = int(opt("--repeat", "3")), float(opt("--duration", "600")), int(opt("--chunk", "16384"))
    ways = opt("--ways", ",".join(WAYS)).split(",")
    _popen_with_rusage()
    print_header()
    print(
        f"paper / ftaqc, {duration:g} s = {round(duration / 1e-3):,} control samples, chunk {chunk:,} rows; "
        f"best of {repeat} interleaved rounds (the machine is shared)"
    )
    best: dict[str, list[float]] = {w: [0.0, float("inf"), float("inf")] for w in ways}
    with tempfile.TemporaryDirectory() as tmp:
        for way in ways:  # a warm-up round, not counted: compiles (or loads) the engines
            fly(way, min(duration, 1.0), os.path.join(tmp, way), chunk)
        for r in range(repeat):
            for way in ways:
                rate, wall, peak = fly(way, duration, os.path.join(tmp, way), chunk)
                b = best[way]
                b[0], b[1], b[2] = max(b[0], rate), min(b[1], wall), min(b[2], peak)
                print(
                    f"  round {r + 1} {way:10s} {rate:11,.0f} steps/s  process {wall:5.2f} s  peak {peak:6.0f} MB",
                    flush=True,
                )
    base = best.get("memory")
    print(f"{'way':10s} {'steps/s of flight':>18s} {'process s':>10s} {'peak MB':>8s}  vs memory (rate, process)")
    for way, (rate, wall, peak) in best.items():
        ratio = f"{rate / base[0]:.2f}x, {wall / base[1]:.2f}x" if base else ""
        print(f"{way:10s} {rate:18,.0f} {wall:10.2f} {peak:8.0f}  {ratio}")


def fly(way: str, duration: float, out: str, chunk: int) -> tuple[float, float, float]:
    """(steps/s of flight time, process wall s, peak MB: its own maxrss, kept by :func:`_popen_with_rusage`) of
    one fresh process flying ``way``."""
    if way == "cli":
        cmd = [sys.executable, "-m", "blfquad", "run", "paper", "--set", f"duration_s={duration}", "--out", out]
    else:
        cmd = [sys.executable, "-c", CHILD, way, str(duration), out, str(chunk)]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    stdout, stderr = proc.communicate()
    wall = time.perf_counter() - t0
    if proc.returncode:
        raise RuntimeError(f"{way}: exit {proc.returncode}: {stderr.strip()[-500:]}")
    peak = proc.rusage.ru_maxrss / 1024  # type: ignore[attr-defined]
    if way == "cli":
        flight = float(re.search(r"flight ([0-9.]+) s", " ".join(stdout.split())).group(1))
        samples = round(duration / 1e-3)
    else:
        line = next(ln for ln in stdout.splitlines() if ln.startswith("flight"))
        flight, samples = float(line.split()[1]), int(line.split()[2])
    return samples / flight, wall, peak


if __name__ == "__main__":
    main()
