"""The regression figures of tests/test_engines.py: the `paper` preset (60 s) flown by every built-in controller,
its Table 3 metrics (MVTE and RMSVTE of the six channels), barrier margins, violations and transmissions, stored
in tests/data/paper-golden.json with the machine and the versions that recorded them.

The test compares a fresh flight with them to a stated tolerance, not bit for bit (docs/reproducibility.md): the
same install on another CPU or C library may round a transcendental function differently in the last bit. Run
this again, and read the diff, when a change of the code is meant to move them.

Usage: python scripts/golden_figures.py [--check]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = ROOT / "tests" / "data" / "paper-golden.json"
CONTROLLERS = ("ftaqc", "ftaqc-lag", "fls-pid", "pid", "se3")
AXES = ("x", "y", "z", "phi", "theta", "psi")
RTOL = 1e-7  # the float figures (why: docs/reproducibility.md, "Regression figures")
TX_RTOL = 5e-3  # the transmission count, an integer that a quantizer level flipped by a last bit can move


def figures(controller: str) -> dict:
    import blfquad

    r = blfquad.simulate("paper", controller, log=False)
    k = r.constraints
    out = {"status": r.status, "violations": k["violations"], "transmissions": r.transmissions}
    out |= {"min_margin": k["min_margin"], "min_margin_raw": k["min_margin_raw"]}
    out |= {f"{a}_{m}": r.metrics[a][m] for a in AXES for m in ("mvte", "rmsvte")}
    return out


def machine() -> dict:
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from _machine import describe

    return describe()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="compare with the stored figures instead of writing them")
    a = ap.parse_args(argv)
    fresh = {c: figures(c) for c in CONTROLLERS}
    if a.check:
        stored = json.loads(GOLDEN.read_text())["figures"]
        bad = [f"{c}.{k}: {stored[c][k]!r} -> {v!r}" for c in fresh for k, v in fresh[c].items() if stored[c][k] != v]
        print("\n".join(bad) or "the same figures, exactly")
        return 0
    doc = {"recorded_on": machine(), "rtol": RTOL, "transmissions_rtol": TX_RTOL, "figures": fresh}
    GOLDEN.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"wrote {GOLDEN}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
