"""Equal-budget tuning of every controller, so that the comparison of Table 3 is fair.

Each controller starts from its preset values (ftaqc: Table 2 with the documented changes; ftaqc-lag: those of
docs/actuator-lag.md; pid: pole placement; fls-pid: the pid gains plus the classic fuzzy scales; se3: RotorPy's
SE3Control gains) and gets the same budget: N random trials (seeded) over its gain groups, each multiplied by a
log-uniform factor in [1/2, 2], then N/4 local trials around the best (factors in [0.8, 1.25]). Objective: the
sum over x, y, z, psi of RMSVTE, each divided by the paper's FLS-PID RMSVTE (Table 3); a flight that is not "ok"
(diverged, or a barrier broken) scores infinity.

The tuning plant is the ``hardware-like`` preset by default (motion-capture sensing with 10 ms latency, 20 ms
rotor lag, a vehicle 10 % heavier than the controllers' model): tuning on the ideal plant rewards gains that no
real vehicle tolerates. ``--scenario paper`` tunes on the ideal plant instead.

Usage: python scripts/tune_equal_budget.py [N] [--scenario NAME] [--write]   (default N = 40, hardware-like).
--write stores the result as a preset: ``hardware-tuned`` (``paper-tuned`` for --scenario paper), which
``blfquad reproduce`` flies beside the untuned presets.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import blfquad
from blfquad.analysis.reproduce import PAPER_TABLE3
from blfquad.scenarios.loader import build_config, controller_gains

AX = ("x", "y", "z", "psi")
POS, ATT, ALL = slice(0, 3), slice(3, 6), slice(0, 6)
XYZ = slice(0, 3)
CONTROLLERS = ("ftaqc", "ftaqc-lag", "fls-pid", "pid", "se3")


def groups(name: str) -> list[tuple[str, slice]]:
    """The six gain groups each controller's search scales (one factor per group)."""
    if name == "ftaqc":
        return [("k1", POS), ("k2", POS), ("k1", ATT), ("k2", ATT), ("kd", ALL), ("delta", ALL)]
    if name == "ftaqc-lag":
        return [("k1", POS), ("k2", POS), ("k1", ATT), ("k2", ATT), ("kd", ALL), ("rate_bandwidth", ALL)]
    if name == "pid":
        return [("kp", POS), ("kd", POS), ("ki", POS), ("kp", ATT), ("kd", ATT), ("ki", ATT)]
    if name == "se3":
        return [("kp_pos", XYZ), ("kd_pos", XYZ), ("kp_att", XYZ), ("kd_att", XYZ)]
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


def tune(scenario: str, name: str, n: int, seed: int = 0):
    base = controller_gains(build_config(scenario).controller, name)
    ng = len(groups(name))
    rng = np.random.default_rng(seed)
    best = (score(blfquad.simulate(scenario, name, log=False)), np.ones(ng))
    start = best[0]
    for k in range(n + n // 4):
        if k < n:
            f = np.exp(rng.uniform(np.log(0.5), np.log(2.0), ng))
        else:
            f = best[1] * np.exp(rng.uniform(np.log(0.8), np.log(1.25), ng))
        s = score(blfquad.simulate(scenario, name, sets=overrides(name, base, f), log=False))
        if s < best[0]:
            best = (s, f)
    return start, best, overrides(name, base, best[1]), tuned_values(name, base, best[1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("n", nargs="?", type=int, default=40, help="random trials per controller (plus n/4 local)")
    ap.add_argument("--scenario", default="hardware-like", help="tuning plant (default hardware-like)")
    ap.add_argument("--write", action="store_true", help="store the tuned gains as a preset")
    args = ap.parse_args()
    n, scenario = args.n, args.scenario
    preset = "paper-tuned" if scenario == "paper" else "hardware-tuned"
    print(f"equal budget on {scenario}: {n} random + {n // 4} local trials per controller, objective = sum RMSVTE/"
          "Table-3 FLS-PID RMSVTE (x, y, z, psi); not ok = infinity")
    toml = [
        "# Written by scripts/tune_equal_budget.py: every controller's gains tuned with the same budget",
        f"# ({n} random + {n // 4} local trials, objective sum of RMSVTE / Table 3 FLS-PID RMSVTE) on `{scenario}`.",
        f'inherit = "{scenario}"',
        "",
    ]
    for name in CONTROLLERS:
        start, (s, f), sets, values = tune(scenario, name, n)
        toml.append(f"[controller.{name}]")
        toml += [f"{k} = {v}" for k, v in values.items()]
        toml.append("")
        res = blfquad.simulate(scenario, name, sets=sets, log=False)
        m = res.metrics
        print(f"{name:9s} objective {start:.3f} -> {s:.3f}  factors {np.round(f, 2).tolist()}  status {res.status}")
        print("          tuned MVTE/RMSVTE " + "  ".join(f"{a} {m[a]['mvte']:.4f}/{m[a]['rmsvte']:.4f}" for a in AX))
    if args.write:
        path = Path(__file__).resolve().parents[1] / f"src/blfquad/scenarios/presets/{preset}.toml"
        path.write_text("\n".join(toml))
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
