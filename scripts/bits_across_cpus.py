"""Which log columns and summary figures move when the code path under the same install changes, and by how much
(docs/reproducibility.md, "Why two machines give different bits").

Flies the `paper` preset (``--duration`` s) with every built-in controller once per *variant*, each in a fresh
process with its own environment, and compares every variant with the first (``host``) column by column:

* ``host``: this machine as it is (numba compiles for the host CPU; numpy and OpenBLAS dispatch to the CPU's
  best kernels);
* ``numba-generic``: ``NUMBA_CPU_NAME=generic`` (LLVM for a baseline x86-64 / arm64, no host features);
* ``numpy-baseline``: ``NPY_DISABLE_CPU_FEATURES`` set to every dispatched feature numpy found on this CPU (its
  baseline kernels only);
* ``openblas-other``: ``OPENBLAS_CORETYPE`` set to another kernel family than the one OpenBLAS picks here
  (scipy's ``expm`` of the attitude filter's discretization multiplies through OpenBLAS);
* ``x0+1ulp``: the start's position perturbed by one unit in the last place (of 1 m): a stand-in for another
  libm, what a last-bit difference anywhere in the loop becomes by the end of the flight.

Prints, per controller and variant, the columns that differ (with the largest difference), whether the summary
and the transmission count are the same bit for bit, and writes ``bits_across_cpus.json`` into ``--out``. An
AVX-512 machine's own paths (numpy's SVML and AVX512F kernels, OpenBLAS's SkylakeX kernels) cannot be run on a
CPU without AVX-512; the variants above are the switches that can.

Usage: python scripts/bits_across_cpus.py [--duration 60] [--out DIR] [--only VARIANT ...]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CONTROLLERS = ("ftaqc", "ftaqc-lag", "fls-pid", "pid", "se3")


def numpy_features() -> list[str]:
    """The dispatched (non-baseline) CPU features numpy uses on this machine."""
    import numpy as np

    try:
        from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    except ImportError:  # numpy < 2
        from numpy.core._multiarray_umath import __cpu_dispatch__, __cpu_features__
    del np
    return [f for f in __cpu_dispatch__ if __cpu_features__.get(f)]


def openblas_other() -> str:
    """A kernel family OpenBLAS does not pick on this CPU but can run (x86-64: SSE3-era Prescott; arm64: the
    generic ARMV8)."""
    import platform

    return "ARMV8" if platform.machine() in ("aarch64", "arm64") else "Prescott"


def variants() -> dict[str, dict[str, str]]:
    return {
        "host": {},
        "numba-generic": {"NUMBA_CPU_NAME": "generic"},
        "numpy-baseline": {"NPY_DISABLE_CPU_FEATURES": " ".join(numpy_features())},
        "openblas-other": {"OPENBLAS_CORETYPE": openblas_other()},
        "x0+1ulp": {"BLFQUAD_BITS_PERTURB_X0": "1"},
    }


_CHILD = r"""
import json, os, sys
import numpy as np
import blfquad
from blfquad.simulation.result import log_columns

if os.environ.get("BLFQUAD_BITS_PERTURB_X0"):  # one ulp of max(|x_j|, 1 m) on each position coordinate
    sys.path.insert(0, os.environ["BLFQUAD_BITS_SCRIPTS"])
    from evidence import perturb_starts
    perturb_starts(1)

out, duration = sys.argv[1], sys.argv[2]
names = [n for n, _ in log_columns()]
for c in sys.argv[3:]:
    r = blfquad.simulate("paper", c, sets=[f"duration_s={duration}"])
    np.save(os.path.join(out, c + ".npy"), np.ascontiguousarray(r.log))
    with open(os.path.join(out, c + ".json"), "w") as fh:
        json.dump({"summary": [float(v).hex() for v in r.summary], "transmissions": r.transmissions,
                   "names": names}, fh)
"""


def fly(variant: str, env_extra: dict[str, str], duration: float, tmp: Path) -> Path:
    where = tmp / variant
    where.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, **env_extra, "BLFQUAD_BITS_SCRIPTS": str(ROOT / "scripts")}
    subprocess.run([sys.executable, "-c", _CHILD, str(where), str(duration), *CONTROLLERS], env=env, check=True)
    return where


def compare(base: Path, other: Path) -> dict[str, dict]:
    import numpy as np

    out = {}
    for c in CONTROLLERS:
        a, b = np.load(base / f"{c}.npy"), np.load(other / f"{c}.npy")
        ja = json.loads((base / f"{c}.json").read_text())
        jb = json.loads((other / f"{c}.json").read_text())
        names = ja["names"]
        cols = {}
        if a.shape == b.shape:
            for j, n in enumerate(names):
                x, y = a[:, j], b[:, j]
                same = (x.view(np.int64) == y.view(np.int64)) | (np.isnan(x) & np.isnan(y))
                if not same.all():
                    d = np.abs(x - y)
                    d = d[np.isfinite(d)]
                    cols[n] = {"rows": int((~same).sum()), "max_abs": float(d.max()) if d.size else float("nan")}
        out[c] = {
            "shape_equal": a.shape == b.shape,
            "summary_equal": ja["summary"] == jb["summary"],
            "transmissions": [ja["transmissions"], jb["transmissions"]],
            "columns": cols,
        }
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=60.0, help="flight length [s] (the paper preset: 60)")
    ap.add_argument("--out", type=Path, default=Path("blfquad-out") / "bits")
    ap.add_argument("--only", nargs="*", help="variants besides host (default: all)")
    a = ap.parse_args(argv)
    vs = variants()
    if a.only:
        vs = {k: v for k, v in vs.items() if k == "host" or k in a.only}
    report: dict[str, dict] = {"variants": vs, "results": {}}
    with tempfile.TemporaryDirectory() as td:
        tmp = Path(td)
        dirs = {name: fly(name, env, a.duration, tmp) for name, env in vs.items()}
        for name in vs:
            if name == "host":
                continue
            res = compare(dirs["host"], dirs[name])
            report["results"][name] = res
            print(f"\n## {name}: {' '.join(f'{k}={v}' for k, v in vs[name].items())}")
            for c, r in res.items():
                cols = r["columns"]
                same = "same" if r["summary_equal"] else "DIFFERENT"
                tx = r["transmissions"]
                head = f"{c:10s} summary {same}, transmissions {tx[0]} / {tx[1]}, {len(cols)} log columns differ"
                print(head)
                for n, d in sorted(cols.items(), key=lambda kv: -kv[1]["rows"])[:8]:
                    print(f"    {n:16s} {d['rows']:6d} rows, max |diff| {d['max_abs']:.3g}")
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "bits_across_cpus.json").write_text(json.dumps(report, indent=1) + "\n")
    print(f"\nwrote {a.out / 'bits_across_cpus.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
