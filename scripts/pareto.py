"""A fair comparison on one tuning budget: the Pareto front of position accuracy, thrust variation and raw margin.

Every controller (ftaqc, ftaqc-lag, fls-pid, pid, se3) gets the same budget on ``hardware-like`` (motion capture
with 10 ms of latency, 20 ms of rotor lag, a vehicle 10 % heavier than the model): its preset gains, then N
random trials (seeded) with each of its six gain groups (scripts/tune_equal_budget.py ``groups``) multiplied by a
log-uniform factor in [1/2, 2]. Each trial is one flight of the preset (60 s), scored on three objectives:

- position RMSVTE: sqrt(x^2 + y^2 + z^2) of the per-axis RMSVTE (Table 3's metric), lower is better;
- U_1 std: the thrust input's standard deviation after the start (result.json ``actuation``), lower is better;
- raw margin: the smallest 1 - |e| / Phi over the flight of the raw errors (``min_margin_raw``), higher is better.

A trial that is not ``ok`` (diverged, or a barrier broken) is off every front. A trial is on the front if no
other trial of any controller is at least as good on all three objectives and better on one. Printed and written:
how many of each controller's trials are on the front, each controller's best on each objective, and whether
ftaqc-lag's best are dominated; a figure (position RMSVTE against U_1 std, the raw margin as the colour).

Usage: python scripts/pareto.py [N] [--seed 0] [--docs]   (default N = 40; --docs writes the table into
docs/results.md between its pareto markers and the figure to docs/img/pareto.png)
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))
from tune_equal_budget import CONTROLLERS, groups, overrides  # noqa: E402

SCENARIO = "hardware-like"
BEGIN, END = "<!-- pareto:begin (scripts/pareto.py --docs) -->", "<!-- pareto:end -->"


def trial(name: str, sets: list[str]) -> dict:
    """One flight's three objectives (None where it is not ok)."""
    import blfquad

    r = blfquad.simulate(SCENARIO, name, sets=sets, log=False)
    c = r.constraints
    ok = r.status == "ok" and c["violations"] == 0 and c["violations_raw"] == 0
    pos = math.sqrt(sum(r.metrics[a]["rmsvte"] ** 2 for a in ("x", "y", "z")))
    return {"ok": ok, "status": r.status, "pos": pos, "u1_std": r.actuation["u1_std"],
            "margin": c["min_margin_raw"], "sets": sets}  # fmt: skip


def trials(name: str, n: int, seed: int) -> list[dict]:
    """The preset's gains, then n seeded random trials (the same stream of factors for every controller)."""
    from blfquad.scenarios.loader import build_config, controller_gains

    base = controller_gains(build_config(SCENARIO).controller, name)
    ng = len(groups(name))
    rng = np.random.default_rng(seed)
    out = [trial(name, [])]
    for _ in range(n):
        f = np.exp(rng.uniform(np.log(0.5), np.log(2.0), ng))
        out.append(trial(name, overrides(name, base, f)))
    return out


def dominates(a: dict, b: dict, margin: bool = True) -> bool:
    """a at least as good as b on all three objectives (two with ``margin`` False), and better on one."""
    ge = a["pos"] <= b["pos"] and a["u1_std"] <= b["u1_std"] and (not margin or a["margin"] >= b["margin"])
    gt = a["pos"] < b["pos"] or a["u1_std"] < b["u1_std"] or (margin and a["margin"] > b["margin"])
    return ge and gt


def front(points: list[dict], margin: bool = True) -> list[dict]:
    """The non-dominated points among the ok ones."""
    ok = [p for p in points if p["ok"]]
    return [p for p in ok if not any(dominates(q, p, margin) for q in ok)]


def summary(runs: dict[str, list[dict]]) -> dict:
    every = [dict(p, controller=c) for c, ps in runs.items() for p in ps]
    fr, fr2 = front(every), front(every, margin=False)
    rows = {}
    for c, ps in runs.items():
        ok = [p for p in ps if p["ok"]]
        rows[c] = {
            "trials": len(ps), "ok": len(ok), "on_front": sum(p["controller"] == c for p in fr),
            "on_front_2": sum(p["controller"] == c for p in fr2),
            "best_pos": min((p["pos"] for p in ok), default=None),
            "best_u1_std": min((p["u1_std"] for p in ok), default=None),
            "best_margin": max((p["margin"] for p in ok), default=None),
            "preset": {k: ps[0][k] for k in ("ok", "pos", "u1_std", "margin")},
        }  # fmt: skip
    return {"rows": rows, "front_size": len(fr), "front_size_2": len(fr2)}


def table(s: dict, n: int, seed: int) -> str:
    def f(v, fmt: str) -> str:
        return "-" if v is None else format(v, fmt)

    lines = [
        f"Equal budget on `{SCENARIO}` (60 s): each controller's preset gains plus {n} random trials, its six gain "
        f"groups scaled by log-uniform factors in [1/2, 2] (seed {seed}); a trial that is not ok is off the front. "
        f"{s['front_size']} trials are on the three-objective front (position RMSVTE and U_1 std lower, raw margin "
        f"higher); {s['front_size_2']} on the front of the first two alone. Generated by `python scripts/pareto.py "
        "--docs`.",
        "",
        "| controller | trials ok | on the front | on the front without the margin | best position RMSVTE [m] "
        "| best U_1 std [m/s^2] | best raw margin | preset: position RMSVTE / U_1 std / raw margin |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for c, r in s["rows"].items():
        p = r["preset"]
        pre = f"{p['pos']:.4f} / {p['u1_std']:.3f} / {p['margin']:.3f}" + ("" if p["ok"] else " (not ok)")
        lines.append(f"| {c} | {r['ok']} of {r['trials']} | {r['on_front']} | {r['on_front_2']} "
                     f"| {f(r['best_pos'], '.4f')} | {f(r['best_u1_std'], '.3f')} | {f(r['best_margin'], '.3f')} "
                     f"| {pre} |")  # fmt: skip
    r, others = s["rows"]["ftaqc-lag"], {c: v for c, v in s["rows"].items() if c != "ftaqc-lag"}
    smooth = min(others.items(), key=lambda kv: kv[1]["best_u1_std"] or math.inf)
    lines += ["", f"Where ftaqc-lag stands: {r['on_front']} of its {r['ok']} ok trials are on the three-objective "
              f"front ({max(v['on_front'] for v in others.values())} at most for any other controller), "
              f"{r['on_front_2']} on the front of accuracy and thrust variation alone; its best raw margin is "
              f"{r['best_margin']:.3f} (the others' best {max(v['best_margin'] for v in others.values()):.3f}), its "
              f"smallest U_1 std {r['best_u1_std']:.3f} m/s^2, {r['best_u1_std'] / smooth[1]['best_u1_std']:.1f}x "
              f"{smooth[0]}'s {smooth[1]['best_u1_std']:.3f}."]  # fmt: skip
    return "\n".join(lines)


def figure(runs: dict[str, list[dict]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from blfquad.control import registry

    every = [dict(p, controller=c) for c, ps in runs.items() for p in ps]
    fr = front(every)
    fig, ax = plt.subplots(figsize=(7.5, 5))
    for c, ps in runs.items():
        ok = [p for p in ps if p["ok"]]
        colour = registry.get(c).colour
        ax.scatter([p["pos"] for p in ok], [p["u1_std"] for p in ok], s=[8 + 60 * max(p["margin"], 0) for p in ok],
                   color=colour, alpha=0.55, label=f"{c} ({len(ok)} ok)")  # fmt: skip
        ax.scatter([ps[0]["pos"]], [ps[0]["u1_std"]], marker="*", s=180, color=colour, edgecolor="k", zorder=3)
    ax.scatter([p["pos"] for p in fr], [p["u1_std"] for p in fr], facecolors="none", edgecolors="k", s=90,
               linewidths=1.0, label="on the front (3 objectives)")  # fmt: skip
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("position RMSVTE [m] (Table 3's metric, sqrt of x^2 + y^2 + z^2)")
    ax.set_ylabel("U_1 std [m/s^2] (result.json actuation)")
    ax.set_title(f"Equal budget on {SCENARIO}: stars = presets, size = raw margin", fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("n", nargs="?", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=ROOT / "blfquad-out" / "pareto")
    ap.add_argument("--docs", action="store_true")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    runs = {}
    for c in CONTROLLERS:
        runs[c] = trials(c, a.n, a.seed)
        n_ok = sum(p["ok"] for p in runs[c])
        print(f"{c}: {n_ok} of {len(runs[c])} ok ({time.perf_counter() - t0:.0f} s)", flush=True)
    s = summary(runs)
    text = table(s, a.n, a.seed)
    print(text)
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "pareto.json").write_text(json.dumps({"summary": s, "runs": runs}, indent=1))
    figure(runs, a.out / "pareto.png")
    if a.docs:
        page = ROOT / "docs" / "results.md"
        doc = page.read_text()
        i, j = doc.index(BEGIN) + len(BEGIN), doc.index(END)
        page.write_text(doc[:i] + "\n" + text + "\n" + doc[j:])
        figure(runs, ROOT / "docs" / "img" / "pareto.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
