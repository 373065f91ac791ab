"""Equal-budget tuning of every controller, to check that the comparison of Table 3 is fair.

Each controller starts from its preset values (ftaqc: Table 2 with the documented changes; pid: pole placement;
fls-pid: the pid gains plus the classic fuzzy scales) and gets the same budget: N random trials (seeded) over
six gain groups, each multiplied by a log-uniform factor in [1/2, 2], then N/4 local trials around the best
(factors in [0.8, 1.25]). Objective: the sum over x, y, z, psi of RMSVTE, each divided by the paper's FLS-PID
RMSVTE (Table 3), on the full paper preset; a flight that is not "ok" scores infinity. The winner is then
re-flown and printed beside the untuned preset. Usage: python scripts/tune_equal_budget.py [N] [--write]
(default N = 40); --write stores the tuned gains as the preset src/blfquad/scenarios/presets/paper-tuned.toml,
which `blfquad reproduce` flies beside the paper preset.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import blfquad
from blfquad.analysis.reproduce import PAPER_TABLE3
from blfquad.scenarios.loader import build_config, controller_gains

AX = ("x", "y", "z", "psi")
POS, ATT = slice(0, 3), slice(3, 6)


def groups(name: str) -> list[tuple[str, slice]]:
    if name == "ftaqc":
        return [("k1", POS), ("k2", POS), ("k1", ATT), ("k2", ATT), ("kd", slice(0, 6)), ("delta", slice(0, 6))]
    if name == "pid":
        return [("kp", POS), ("kd", POS), ("ki", POS), ("kp", ATT), ("kd", ATT), ("ki", ATT)]
    return [("kp", POS), ("kd", POS), ("kp_scale", POS), ("kp", ATT), ("kd", ATT), ("kp_scale", ATT)]


def tuned_values(name: str, base, factors) -> dict[str, list[float]]:
    vals = {k: np.array(getattr(base, k), dtype=float) for k, _ in groups(name)}
    for (k, sl), f in zip(groups(name), factors, strict=True):
        vals[k][sl] *= f
    return {k: [float(f"{x:.4g}") for x in v] for k, v in vals.items()}


def overrides(name: str, base, factors) -> list[str]:
    return [f"controller.{k}=[{','.join(repr(x) for x in v)}]" for k, v in tuned_values(name, base, factors).items()]


def score(res) -> float:
    if res.status != "ok":
        return float("inf")
    return sum(res.metrics[a]["rmsvte"] / PAPER_TABLE3["fls-pid"][a]["rmsvte"] for a in AX)


def tune(name: str, n: int, seed: int = 0):
    base = controller_gains(build_config("paper").controller, name)
    rng = np.random.default_rng(seed)
    best = (score(blfquad.simulate("paper", name, log=False)), np.ones(6))
    start = best[0]
    for k in range(n + n // 4):
        if k < n:
            f = np.exp(rng.uniform(np.log(0.5), np.log(2.0), 6))
        else:
            f = best[1] * np.exp(rng.uniform(np.log(0.8), np.log(1.25), 6))
        s = score(blfquad.simulate("paper", name, sets=overrides(name, base, f), log=False))
        if s < best[0]:
            best = (s, f)
    return start, best, overrides(name, base, best[1]), tuned_values(name, base, best[1])


def main() -> None:
    args = [a for a in sys.argv[1:] if a != "--write"]
    n = int(args[0]) if args else 40
    print(f"equal budget: {n} random + {n // 4} local trials per controller, objective = sum RMSVTE/Table-3 FLS-PID")
    toml = [
        "# Written by scripts/tune_equal_budget.py: the paper preset with every controller's gains tuned with the",
        f"# same budget ({n} random + {n // 4} local trials, objective sum of RMSVTE / Table 3 FLS-PID RMSVTE).",
        'inherit = "paper"',
        "",
    ]
    for name in ("ftaqc", "fls-pid", "pid"):
        start, (s, f), sets, values = tune(name, n)
        toml.append(f"[controller.{name}]")
        toml += [f"{k} = {v}" for k, v in values.items()]
        toml.append("")
        res = blfquad.simulate("paper", name, sets=sets, log=False)
        m = res.metrics
        print(f"{name:8s} objective {start:.3f} -> {s:.3f}  factors {np.round(f, 2).tolist()}")
        print("         tuned MVTE/RMSVTE " + "  ".join(f"{a} {m[a]['mvte']:.4f}/{m[a]['rmsvte']:.4f}" for a in AX))
        print("         " + " ".join(sets))
    if "--write" in sys.argv:
        path = Path(__file__).resolve().parents[1] / "src/blfquad/scenarios/presets/paper-tuned.toml"
        path.write_text("\n".join(toml))
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
