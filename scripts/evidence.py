"""Every figure the docs quote about a flight, from a fresh run: the evidence that cannot go stale.

Each case (:data:`CASES`) flies what a page of docs/ (or the README) quotes and renders the quoted phrases from
the fresh figures. ``--write`` stores them in docs/evidence.json and renders docs/evidence.md (the list of cases,
their commands, figures and phrases; with ``--long`` also the figures of the long cases: docs/img/ablation.png and
docs/img/trigger-sweep.png); ``--check`` flies them again and fails when a phrase differs from the stored one or
is missing from its page. tests/test_evidence.py does the same: the quick cases in the test suite, the long ones
behind the ``long`` marker (``make test-long``, which .ci/run also runs).

A quoted figure changes when the code does: then run ``python scripts/evidence.py --write --long``, read the diff
of docs/evidence.md, and change the pages where a phrase moved (``--check`` says which).

Not covered (they come from their own scripts, which regenerate their tables): the Monte Carlo tables
(scripts/robustness_table.py), the ftaqc-lag targets (scripts/ftaqc_lag_targets.py), the RotorPy cross-check
(scripts/crosscheck_table.py), the fault table (scripts/fault_table.py) and every timing.

Usage: python scripts/evidence.py [--write] [--check] [--long | --all] [--only ID ...]
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import re
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
EVIDENCE_JSON = ROOT / "docs" / "evidence.json"
EVIDENCE_MD = ROOT / "docs" / "evidence.md"
AXES4 = ("x", "y", "z", "psi")


@dataclass(frozen=True)
class Case:
    id: str
    what: str
    commands: tuple[str, ...]
    compute: Callable[[], tuple[dict[str, Any], dict[str, list[str]]]]  # -> (figures, {page: [phrases]})
    long: bool = False
    rtol: float = 0.0  # beyond one unit of each number's last digit; why, in docs/evidence.md ("Tolerances")
    chaotic: tuple[tuple[str, float, str], ...] = ()  # (phrase prefix, its rtol, why): figures near a bifurcation

    def tolerance(self, phrase: str) -> float:
        """The relative tolerance of one of this case's phrases: its chaotic prefix's, else the case's."""
        return max([self.rtol, *(r for pre, r, _ in self.chaotic if phrase.startswith(pre))])


CASES: list[Case] = []


def case(id: str, what: str, *commands: str, long: bool = False, rtol: float = 0.0, chaotic=()):
    def deco(fn):
        CASES.append(Case(id, what, tuple(commands), fn, long, rtol, tuple(chaotic)))
        return fn

    return deco


@functools.cache
def _fly(scenario: str, controller: str, sets: tuple[str, ...] = (), log: bool = False):
    import blfquad

    return blfquad.simulate(scenario, controller, sets=list(sets), log=log)


def fly(scenario: str, controller: str, *sets: str, log: bool = False):
    """One flight, flown once per process (the cases share some)."""
    return _fly(scenario, controller, tuple(sets), log)


def f4(v: float) -> str:
    return f"{v:.4f}"


def when(r) -> str:
    return "-" if r.status_time_s is None else f"{r.status_time_s:.3f} s"


# ---- Table 3 and the comparisons (README.md, docs/results.md) --------------------------------------------------
TABLE_CONTROLLERS = ("ftaqc", "ftaqc-lag", "fls-pid", "pid", "se3")


@case("table3", "Table 3 in simulation: the `paper` preset, 60 s, every controller", "blfquad reproduce")
def _table3():
    from blfquad.analysis.reproduce import PAPER_TABLE3 as P

    res = {c: fly("paper", c) for c in TABLE_CONTROLLERS}
    figures: dict[str, Any] = {c: {a: res[c].metrics[a] for a in AXES4} for c in res}
    figures["status"] = {c: r.status for c, r in res.items()}
    figures["violations"] = {c: r.constraints["violations"] for c, r in res.items()}
    rows = []
    for a in AXES4:
        cells = [f"{P[c][a]['mvte']:.4f} / {P[c][a]['rmsvte']:.4f}" for c in ("ftaqc", "fls-pid")]
        cells += [f"{res[c].metrics[a]['mvte']:.4f} / {res[c].metrics[a]['rmsvte']:.4f}" for c in res]
        rows.append(f"| {a} | " + " | ".join(cells) + " |")
    ok = all(r.status == "ok" and r.constraints["violations"] == 0 for r in res.values())
    rows.append(("All five fly with status `ok` and zero barrier violations" if ok else "NOT ALL OK") + " (raw and")
    ratios = {}
    for c in ("ftaqc", "fls-pid"):
        rs = [P[c][a][m] / res[c].metrics[a][m] for a in AXES4 for m in ("mvte", "rmsvte")]
        ratios[c] = (min(rs), max(rs))
    figures["ratios"] = ratios
    (lo, hi), (lo2, hi2) = ratios["ftaqc"], ratios["fls-pid"]
    phrase = f"The simulated errors are {lo:.1f}-{hi:.1f}x below Table 3's for ftaqc and {lo2:.1f}-{hi2:.0f}x"
    phrase += " for fls-pid"
    wins = sum(res["ftaqc"].metrics[a][m] < res["fls-pid"].metrics[a][m] for a in AXES4 for m in ("mvte", "rmsvte"))
    figures["ftaqc_wins"] = wins
    win = f"**ftaqc beats fls-pid on {wins} of the 8"
    yaw = res["ftaqc"].metrics["psi"]
    psi = [yaw[m] / res[c].metrics["psi"][m] for c in ("fls-pid", "pid") for m in ("mvte", "rmsvte")]
    lose = min(psi), max(psi)
    figures["psi_loss"] = lose
    loses = f"loses psi to both baselines by a factor of {lose[0]:.0f} to {lose[1]:.0f}"
    return figures, {
        "README.md": [*rows, win, loses],
        "docs/results.md": [*rows, phrase, win, loses],
    }


@case(
    "wins",
    "Table 3's comparison on four presets: wins out of 8 against fls-pid",
    "blfquad reproduce   # table3.md, one section per preset",
)
def _wins():
    from blfquad.analysis.reproduce import wins_over_fls_pid

    figures: dict[str, Any] = {}
    rows = []
    for preset in ("paper", "hardware-like", "paper-tuned", "hardware-tuned"):
        meas = {c: {a: fly(preset, c).metrics[a] for a in AXES4} for c in TABLE_CONTROLLERS}
        w = {c: wins_over_fls_pid(meas, c) for c in TABLE_CONTROLLERS if c != "fls-pid"}
        figures[preset] = w
        rows.append(f"| `{preset}` | " + " | ".join(f"{w[c]}/8" for c in ("ftaqc", "ftaqc-lag", "pid", "se3")) + " |")
    return figures, {"docs/results.md": rows}


@case("paper-verbatim", "every printed value of the paper (`paper-verbatim`)", "blfquad run paper-verbatim")
def _verbatim():
    r = fly("paper-verbatim", "ftaqc")
    c = r.constraints
    figures = {"status": r.status, "time": r.status_time_s, "first_violation": c["first_violation_time_s"]}
    phrase = f"barrier breached at {c['first_violation_time_s']:.3f} s, tipped over at {r.status_time_s:.3f} s"
    return figures, {"docs/results.md": [f"(`paper-verbatim`: {phrase})"], "docs/derivation.md": [phrase]}


@case(
    "ftaqc-lag-paper",
    "ftaqc-lag on the ideal plant and on `mocap`, against ftaqc and pid",
    "blfquad run paper -c ftaqc-lag",
    "blfquad run mocap -c ftaqc-lag",
)
def _lag():
    lag, ft, pid = fly("paper", "ftaqc-lag"), fly("paper", "ftaqc"), fly("paper", "pid")
    mocap = fly("mocap", "ftaqc-lag")

    def xyz(r):
        return " / ".join(f4(r.metrics[a]["rmsvte"]) for a in ("x", "y", "z"))

    sat = mocap.to_dict()["rotor_saturated_samples"] / mocap.samples
    more = lag.transmissions / ft.transmissions - 1.0
    figures = {"transmissions": [lag.transmissions, ft.transmissions], "mocap_saturated_fraction": sat}
    return figures, {
        "docs/results.md": [
            f"On the ideal plant its x, y, z RMSVTE are {xyz(lag)} m (ftaqc {xyz(ft)}) and its psi RMSVTE "
            f"{f4(lag.metrics['psi']['rmsvte'])} rad (pid {f4(pid.metrics['psi']['rmsvte'])}, ftaqc "
            f"{f4(ft.metrics['psi']['rmsvte'])})",
            f"{100 * abs(more):.0f} % {'more' if more > 0 else 'fewer'} quantizer transmissions "
            f"({lag.transmissions:,} against {ft.transmissions:,} in 60 s of the `paper` preset)",
            f"({100 * sat:.0f} % of the samples of the `mocap` preset hit a rotor limit",
        ]
    }


# ---- docs/derivation.md -----------------------------------------------------------------------------------------
@case("gravity-ff-off", "gravity feed-forward off", "blfquad run paper --set controller.gravity_ff=false")
def _gravity():
    r = fly("paper", "ftaqc", "controller.gravity_ff=false", log=True)
    base = fly("paper", "ftaqc")
    c = r.constraints
    t = r.time
    low = float((r.column("z") - r.column("z_ref"))[t >= 3.0].mean())
    figures = {
        "status": r.status,
        "violations": c["violations"],
        "min_margin": c["min_margin"],
        "min_margin_raw": c["min_margin_raw"],
        "z_rmsvte": r.metrics["z"]["rmsvte"],
        "z_mean_error_after_3s": low,
    }
    return figures, {
        "docs/derivation.md": [
            f"the flight still ends `{r.status}` with {c['violations']} violations (smallest margin "
            f"{c['min_margin']:.3f}, raw {c['min_margin_raw']:.3f})",
            f"z sits {abs(low):.2f} m {'low' if low < 0 else 'high'} (mean z error from t = 3 s on)",
            f"z RMSVTE is {r.metrics['z']['rmsvte']:.3f} m (vs {base.metrics['z']['rmsvte']:.4f} m)",
        ]
    }


@case("phi2-adapt", "Phi_{i,2} adjusted online", "blfquad run paper --set boundary2.adapt=true")
def _phi2():
    r = fly("paper", "ftaqc", "boundary2.adapt=true")
    c = r.constraints
    figures = {"status": r.status, "time": r.status_time_s, **c}
    return figures, {
        "docs/derivation.md": [
            f"the {c['first_violation_channel']} barrier is breached at {c['first_violation_time_s']:.3f} s, "
            f"{c['violations']:,} samples violate it ({c['violations_raw']:,} with the raw errors) and the vehicle "
            f"tips over at {r.status_time_s:.3f} s"
        ]
    }


FILTER_SCAN = (1, 10, 15, 17, 20, 25, 30)


@case(
    "filter-scan",
    "the command filter's bandwidth, Table 2's 1 rad/s and up",
    "blfquad run paper --set controller.filter_wn=[W,W,W,W,W,W]",
)
def _filter():
    figures, bad, good = {}, [], []
    for w in FILTER_SCAN:
        r = fly("paper", "ftaqc", f"controller.filter_wn=[{w},{w},{w},{w},{w},{w}]")
        c = r.constraints
        figures[str(w)] = {"status": r.status, "first_violation_time_s": c["first_violation_time_s"]}
        if c["violations"]:
            bad.append((w, c["first_violation_time_s"], r.status))
        else:
            good.append(w)
    breach = ", ".join(f"{t:.3f} s for {w}" for w, t, _ in bad if w != 1)
    phrase = (
        f"{', '.join(str(w) for w, _, _ in bad)} rad/s breach the barrier (at {breach}); "
        f"{', '.join(map(str, good))} fly with zero violations"
    )
    return figures, {"docs/derivation.md": [phrase]}


@case("cross-term", "eq. 31's printed cross-term sign", "blfquad run paper --set controller.cross_term_sign=-1")
def _cross():
    r, base = fly("paper", "ftaqc", "controller.cross_term_sign=-1"), fly("paper", "ftaqc")
    a, b = r.metrics["psi"]["rmsvte"], base.metrics["psi"]["rmsvte"]
    figures = {"status": r.status, "psi_rmsvte": a, "psi_rmsvte_paper": b}
    return figures, {
        "docs/derivation.md": [
            f"the `paper` preset still flies (`{r.status}`) but its psi RMSVTE is {a / b:.1f}x larger "
            f"({a:.4f} vs {b:.4f} rad)"
        ]
    }


@case("margins", "the two barrier margins of the `paper` flight", "blfquad run paper")
def _margins():
    c = fly("paper", "ftaqc").constraints
    return dict(c), {
        "docs/derivation.md": [
            f"the raw `e_{{i,1}}` margin is the smaller one on the `paper` preset ({c['min_margin_raw']:.3f} against "
            f"{c['min_margin']:.3f})"
        ]
    }


def _sweep_sets() -> list[tuple[str, float, str]]:
    sys.path.insert(0, str(ROOT / "tests"))
    from test_ftaqc import _sweep_overrides  # the 24 flights of the test

    return _sweep_overrides()


@case(
    "sweep-25",
    "every chosen value at 0.75x and 1.25x (24 flights; tests/test_ftaqc.py)",
    "python -m pytest tests/test_ftaqc.py -k moved_25_percent",
)
def _sweep():
    rows = []
    for name, factor, override in _sweep_sets():
        r = fly("paper", "ftaqc", override)
        rows.append((name, factor, r.status, r.constraints))
    ok = all(s == "ok" and c["violations"] == 0 for _, _, s, c in rows)
    comp = min(rows, key=lambda t: t[3]["min_margin"])
    raw = min(rows, key=lambda t: t[3]["min_margin_raw"])
    figures = {"all_ok": ok, "min_margin": [comp[0], comp[1], comp[3]["min_margin"]]}
    figures["min_margin_raw"] = [raw[0], raw[1], raw[3]["min_margin_raw"]]
    phrase = (
        f"All {len(rows)} flights end `ok` with zero violations" if ok else "NOT ALL OK"
    ) + (
        f"; the smallest barrier margin `(Phi - |z|)/Phi` among them is {comp[3]['min_margin']:.2f} ({comp[0]} x"
        f"{comp[1]}), the smallest raw one {raw[3]['min_margin_raw']:.2f} ({raw[0]} x{raw[1]})"
    )
    return figures, {"docs/derivation.md": [phrase]}


@case(
    "start-limits",
    "start transients against the velocity barrier: a 10-s period, a 0.3 m offset, a constant Phi_{i,2}",
    "blfquad run paper --set reference.period_s=10",
    "blfquad run paper --set initial.position=[0.3,1.5,2.0]",
    'blfquad run paper --set boundary2.kind="constant" [--set reference.period_s=10]',
)
def _start():
    p10 = fly("paper", "ftaqc", "reference.period_s=10.0")
    off = fly("paper", "ftaqc", "initial.position=[0.3,1.5,2.0]")
    c10 = fly("paper", "ftaqc", "reference.period_s=10.0", 'boundary2.kind="constant"')
    cst = fly("paper", "ftaqc", 'boundary2.kind="constant"')
    base = fly("paper", "ftaqc")
    figures = {
        "period10": p10.constraints,
        "offset": off.constraints,
        "constant_period10": {"status": c10.status, **c10.constraints},
        "constant_z_rmsvte": cst.metrics["z"]["rmsvte"],
    }
    k10, ko, kc = p10.constraints, off.constraints, c10.constraints
    return figures, {
        "docs/derivation.md": [
            f"With a 10 s reference period the `z_{{1,2}}` of x crosses `Phi_{{1,2}}` at "
            f"{k10['first_violation_time_s']:.3f} s, with a start 0.3 m off in x at "
            f"{ko['first_violation_time_s']:.3f} s",
            f"A constant `Phi_{{i,2}}` (`boundary2.kind = \"constant\"`) does not save the 10 s period: its "
            f"compensated margin stays positive ({kc['min_margin']:.4f}) but the raw errors break the "
            f"{kc['first_violation_channel']} barrier at {kc['first_violation_time_s']:.3f} s",
            f"it more than doubles the z RMSVTE of the `paper` preset ({cst.metrics['z']['rmsvte']:.4f} vs "
            f"{base.metrics['z']['rmsvte']:.4f} m)",
        ]
    }


@case("motor-lag", "a 20 ms motor lag (`motor-lag` preset)", "blfquad run motor-lag")
def _motor():
    r = fly("motor-lag", "ftaqc")
    c = r.constraints
    return dict(c), {
        "docs/derivation.md": [
            f"the {c['first_violation_channel']} barrier is touched for {c['violations']} samples at "
            f"{c['first_violation_time_s']:.3f} s (start transient), then the flight is clean"
        ]
    }


# ---- the metric window (docs/result-schema.md, docs/derivation.md) ---------------------------------------------
@case(
    "metric-window",
    "MVTE over the whole flight and from t = 3 s on (metrics.from_s)",
    "blfquad run paper",
    "blfquad run paper --set metrics.from_s=3",
)
def _window():
    r = fly("paper", "ftaqc", log=True)
    late = fly("paper", "ftaqc", "metrics.from_s=3.0")
    ex = abs(r.column("x") - r.column("x_ref"))
    k = int(ex.argmax())
    figures = {
        "x_mvte": r.metrics["x"]["mvte"],
        "x_mvte_time_s": float(r.time[k]),
        "x_mvte_from_3s": late.metrics["x"]["mvte"],
        "x_rmsvte_from_3s": late.metrics["x"]["rmsvte"],
        "window_from_3s": late.metrics_window,
    }
    phrase = (
        f"ftaqc's x MVTE on the `paper` preset, {r.metrics['x']['mvte']:.4f} m, is reached at "
        f"t = {r.time[k]:.3f} s; from t = 3 s on (`metrics.from_s = 3`) it is {late.metrics['x']['mvte']:.4f} m"
    )
    return figures, {"docs/result-schema.md": [phrase], "docs/derivation.md": [phrase]}


@case(
    "result-example",
    "the example of docs/result-schema.md",
    "blfquad run paper --out DIR",
    rtol=1e-9,  # full-precision floats: a start one ulp off moves them by ~1e-14 (scripts/evidence.py --perturb 1)
)
def _example():
    r = fly("paper", "ftaqc")
    lines = [f'"{a}": {{"mvte": {r.metrics[a]["mvte"]!r}, "rmsvte": {r.metrics[a]["rmsvte"]!r}}}' for a in r.metrics]
    c = r.constraints
    lines += [f'"min_margin": {c["min_margin"]!r}', f'"min_margin_raw": {c["min_margin_raw"]!r}']
    lk = r.link
    lines += [f'"bits_per_s": {lk["bits_per_s"]!r}', f'"entropy_bits_per_s": {lk["entropy_bits_per_s"]!r}']
    lines.append(f'"transmissions": {r.transmissions}')
    act = r.actuation
    lines += [f'"{k}": {act[k]!r}' for k in ("rotor_tv_rate_n_per_s", "u1_std", "u1_hf_share", "control_energy_n2s")]
    return {"metrics": r.metrics, "constraints": c, "actuation": act}, {"docs/result-schema.md": lines}


# ---- docs/boundary.md ---------------------------------------------------------------------------------------------
DT_K = (0.05, 0.1, 0.2, 0.3, 0.5)


@case("dt-k-scan", "the transition time dt_k of eq. 7", "blfquad run paper --set boundary.dt_k_s=T")
def _dtk():
    figures, parts = {}, []
    for d in DT_K:
        r = fly("paper", "ftaqc", f"boundary.dt_k_s={d}")
        c = r.constraints
        figures[str(d)] = {"status": r.status, "violations": c["violations"], "min_margin_raw": c["min_margin_raw"]}
        parts.append(f"{c['min_margin_raw']:.3f} at {d:g} s")
    ok = all(v["status"] == "ok" and v["violations"] == 0 for v in figures.values())
    head = (
        f"every value from {DT_K[0]:g} to {DT_K[-1]:g} s flies `ok` with zero violations"
        if ok
        else "NOT EVERY dt_k FLIES"
    )
    return figures, {"docs/boundary.md": [head, "smallest raw margin " + ", ".join(parts)]}


# ---- the link and the trigger (docs/quantizer.md) ------------------------------------------------------------------
@case(
    "link-paper",
    "the cost of communication on the `paper` preset, every controller",
    "blfquad run paper -c C   # result.json: quantizer",
)
def _link():
    rows, figures = [], {}
    for c in TABLE_CONTROLLERS:
        r = fly("paper", c)
        lk = r.link
        figures[c] = {"transmissions": r.transmissions, **{k: v for k, v in lk.items() if k != "channels"}}
        rows.append(
            f"| {c} | {r.transmissions:,} | {lk['bits_per_transmission']:.2f} | "
            f"{lk['entropy_bits_per_transmission']:.2f} | {lk['bits_per_s']:,.0f} | {lk['entropy_bits_per_s']:,.0f} "
            f"| {lk['float_bits_per_s'] / lk['bits_per_s']:.0f}x |"
        )
    ft = fly("paper", "ftaqc")
    per = ft.link["channels"]
    share = {ch: v["transmissions"] / ft.samples for ch, v in per.items()}
    figures["ftaqc_share"] = share
    chans = " / ".join(f"{v['transmissions']:,}" for v in per.values())
    levels = " / ".join(str(v["levels"]) for v in per.values())
    return figures, {
        "docs/quantizer.md": [
            *rows,
            f"ftaqc's u_1..u_6 change level {chans} times in 60 s",
            f"u_4 and u_5 on {100 * share['u4']:.0f} % and {100 * share['u5']:.0f} % of the samples",
            f"levels in use {levels}",
            f"{ft.link['float_bits_per_s']:,.0f} bit/s",
        ],
        "docs/results.md": [
            f"ftaqc sends {ft.link['bits_per_s']:,.0f} bit/s against {ft.link['float_bits_per_s']:,.0f} bit/s of 32-bit"
            " floats"
        ],
    }


@case(
    "trigger-sweep",
    "the event trigger's threshold, ftaqc, ftaqc-lag and pid",
    "python scripts/trigger_sweep.py",
    chaotic=[
        (
            "| ftaqc-lag | fixed ",
            0.15,
            "ftaqc-lag under the fixed rule: which samples transmit is a bifurcating function of the last bits; "
            "three code paths (an Intel Xeon and an AMD EPYC with scipy's expm, the EPYC with today's) gave "
            "68,365-68,972 and 89,637-91,047 transmissions and z RMSVTE 0.0310-0.0330: 6 % apart, compared at 15 %",
        )
    ],
)
def _trigger():
    sys.path.insert(0, str(ROOT / "scripts"))
    import trigger_sweep as ts

    rows = ts.sweep("paper")
    table = ts.markdown(rows, "paper").splitlines()[4:]  # the rows
    pick = next(r for r in rows if r["controller"] == "ftaqc" and r["rule"] == "relative" and r["threshold"] == 0.1)
    base = next(r for r in rows if r["controller"] == "ftaqc" and r["rule"] == "none")
    more = pick["position_rmsvte"] / base["position_rmsvte"] - 1.0
    phrase = f"brings it to {pick['bits_per_s']:,.0f} bit/s for {100 * more:.0f} % more position RMSVTE"
    return {"rows": rows}, {"docs/quantizer.md": table, "docs/results.md": [phrase]}


# ---- docs/ablation.md -----------------------------------------------------------------------------------------------
@case(
    "quantizer-z",
    "what the quantizer costs each controller on the `paper` preset (z RMSVTE)",
    'blfquad run paper -c C [--set quantizer.enabled=false | --set quantizer.placement="commands"]',
)
def _qz():
    figures, rows = {}, []
    for c in TABLE_CONTROLLERS:
        off = fly("paper", c, "quantizer.enabled=false")
        ch = fly("paper", c)
        co = fly("paper", c, 'quantizer.placement="commands"')
        z = [r.metrics["z"]["rmsvte"] for r in (off, ch, co)]
        pos = [math.sqrt(sum(r.metrics[a]["rmsvte"] ** 2 for a in "xyz")) for r in (off, ch, co)]
        figures[c] = {"z": z, "position": pos}
        rows.append(f"| {c} | " + " | ".join(f4(v) for v in z) + " | " + " | ".join(f4(v) for v in pos) + " |")
    import numpy as np

    u3 = {c: fly("paper", c, log=True).column("u3_q") for c in ("fls-pid", "ftaqc")}
    n = {c: int((np.diff(np.concatenate(([0.0], v))) != 0).sum()) for c, v in u3.items()}
    levels, counts = np.unique(u3["fls-pid"][3000:], return_counts=True)  # from t = 3 s on
    top = levels[np.argsort(counts)[::-1][:3]]
    figures["u3"] = {"changes": n, "levels": top.tolist()}
    rows.append(
        f"`u_3` of fls-pid changes level {n['fls-pid']:,} times in 60 s, ftaqc's {n['ftaqc']:,} times; both sit mostly"
        f" on {top[0]:.3f} m/s^2, with {top[1]:.3f} and {top[2]:.3f} the neighbouring levels"
    )
    return figures, {"docs/ablation.md": rows}


@case(
    "rbf-static-map",
    "eq. 32's weights against eta phi / gamma, sample by sample (10 s of `paper`, Python loop)",
    "python scripts/evidence.py --only rbf-static-map",
)
def _rbf():
    import numpy as np

    from blfquad.control import common as cm
    from blfquad.control import ftaqc as ft
    from blfquad.control.rbf import rbf_basis
    from blfquad.plant.native import NativePlant
    from blfquad.simulation import engine as en
    from blfquad.simulation.build import pack
    from blfquad.simulation.loop import fly as loop_fly
    from blfquad.simulation.runner import resolve

    cfg, gains = resolve("paper", "ftaqc", ["duration_s=10.0"])
    p = pack(cfg, "ftaqc", gains)
    plant = NativePlant(p.pp, p.dp, p.n_sub, p.plant_dt)
    cent, width, n = np.asarray(gains.rbf_centres), gains.rbf_width, len(gains.rbf_centres)
    gamma = np.asarray(gains.gamma)
    phi = np.empty(n)
    dev, gain = [[] for _ in range(6)], [[] for _ in range(6)]
    o_w = ft.G_W

    def law(t, meas, ref, out):
        before = p.cs[o_w : o_w + 6 * ft.MAX_NODES].copy()
        en.controller_step(p.cid, t, meas, ref, p.cp, p.cs, out)
        after = p.cs[o_w : o_w + 6 * ft.MAX_NODES]
        xd = (ref[0], ref[1], ref[2], out[cm.OUT_ATT], out[cm.OUT_ATT + 1], ref[9])
        for i in range(6):
            rbf_basis(np.array([meas[i] - xd[i], meas[6 + i]]), cent, width, phi)
            z2, p2 = out[cm.OUT_Z2 + i], out[cm.OUT_PHI2 + i]
            eta = z2 / max(p2 * p2 - z2 * z2, 1e-9 * p2 * p2)
            if abs(eta) < 1e-6:
                continue
            target = eta * phi / gamma[i]
            w1 = after[i * ft.MAX_NODES : i * ft.MAX_NODES + n]
            dev[i].append(float(np.linalg.norm(w1 - target) / np.linalg.norm(target)))
            gain[i].append(float(before[i * ft.MAX_NODES : i * ft.MAX_NODES + n] @ phi) / eta)

    loop_fly(plant, law, p, False)
    med_dev = max(float(np.median(d[1:])) for d in dev)
    gains_med = [float(np.median(g[1:])) for g in gain]
    tau_ms = 1000.0 / (gains.chi[0] * gains.gamma[0])
    k = sum(gains_med) / 6.0
    kd = round(1.0 + k, 3)
    on, off = fly("paper", "ftaqc"), fly("paper", "ftaqc", "controller.rbf=false")
    eq = fly("paper", "ftaqc", "controller.rbf=false", f"controller.kd=[{kd},{kd},{kd},{kd},{kd},{kd}]")
    learn = fly("paper", "ftaqc", "controller.gamma=[0.01,0.01,0.01,0.01,0.01,0.01]")

    def xyzpsi(r):
        return " / ".join(f4(r.metrics[a]["rmsvte"]) for a in AXES4)

    figures = {
        "tau_ms": tau_ms,
        "max_median_relative_deviation": med_dev,
        "median_gain_per_channel": gains_med,
        "kd_equivalent": kd,
        "learn_status": [learn.status, learn.status_time_s],
    }
    return figures, {
        "docs/ablation.md": [
            f"1/(chi gamma) = {tau_ms:.2f} ms",
            f"the weights after a sample equal `eta phi / gamma` of that sample to a relative {med_dev:.0e} (median,"
            " worst channel)",
            f"`W^T phi = {min(gains_med):.3f}-{max(gains_med):.3f} eta` (median over the samples, per channel)",
            f"| RBF on (Table 2) | {xyzpsi(on)} | {on.constraints['min_margin_raw']:.3f} |",
            f"| RBF off | {xyzpsi(off)} | {off.constraints['min_margin_raw']:.3f} |",
            f"| RBF off, `k_d = {kd}` | {xyzpsi(eq)} | {eq.constraints['min_margin_raw']:.3f} |",
            f"`gamma_i = 0.01` on every channel, ftaqc `{learn.status}` at {learn.status_time_s:.2f} s"
            if learn.status_time_s is not None
            else f"`gamma_i = 0.01` on every channel, ftaqc `{learn.status}`",
        ]
    }


@case(
    "compensation-size",
    "how large the compensation signal q_{i,1} is (the `paper` flight's log: q1 = e1 - z1)",
    "blfquad run paper  # trajectory: z1_*, x, x_ref, phi_d ...",
)
def _comp():
    import numpy as np

    r = fly("paper", "ftaqc", log=True)
    ratios = {}
    for a in ("x", "y", "z", "phi", "theta", "psi"):
        ref = {"phi": "phi_d", "theta": "theta_d", "psi": "psi_ref"}.get(a, f"{a}_ref")
        e1 = r.column(a) - r.column(ref)
        q1 = e1 - r.column(f"z1_{a}")
        ratios[a] = float(np.sqrt(np.mean(q1 * q1)) / np.sqrt(np.mean(e1 * e1)))
    off = fly("paper", "ftaqc", "controller.compensation=false")
    hw = fly("hardware-like", "ftaqc", "controller.compensation=false")
    hwc = hw.constraints
    return {"rms_q1_over_rms_e1": ratios, "hardware_like_off": hwc}, {
        "docs/ablation.md": [
            "RMS(q_{i,1}) / RMS(e_{i,1}) = " + " / ".join(f"{ratios[a]:.2f}" for a in ratios),
            f"| compensation off | {' / '.join(f4(off.metrics[a]['rmsvte']) for a in AXES4)} "
            f"| {off.constraints['min_margin_raw']:.3f} |",
            f"on `hardware-like`, without it the {hwc['first_violation_channel']} barrier breaks at "
            f"{hwc['first_violation_time_s']:.3f} s",
        ]
    }


@case(
    "ablation",
    "every ingredient off, one at a time, on the five scenarios, every controller (200 flights)",
    "blfquad ablate standard -c all --out DIR",
    long=True,
)
def _ablation():
    import tempfile

    from blfquad.analysis.ablate import ablate, ablation_markdown

    with tempfile.TemporaryDirectory() as tmp:
        doc = ablate(["standard"], ["ftaqc", "ftaqc-lag", "pid", "fls-pid", "se3"], Path(tmp))
        png = (Path(tmp) / "ablation.png").read_bytes()
    _ablation.png = png  # for --write
    md = ablation_markdown(doc).splitlines()
    glance, inside = [], False  # the at-a-glance rows of every controller (not the per-scenario tables)
    for line in md:
        if line.startswith(("## ", "### ")):
            inside = line.startswith("## ")
        elif inside and line.startswith("| ") and not line.startswith("| ingredient"):
            glance.append(line)
    flights = [{k: v for k, v in f.items() if k != "wall_time_s"} for f in doc["flights"]]
    return {"flights": flights}, {"docs/ablation.md": glance}


# ---- running, storing, checking ------------------------------------------------------------------------------------
def selected(long: bool, all_: bool, only: list[str] | None) -> list[Case]:
    if only:
        known = {c.id for c in CASES}
        bad = [i for i in only if i not in known]
        if bad:
            raise SystemExit(f"--only: unknown case {', '.join(bad)} (cases: {', '.join(sorted(known))})")
        return [c for c in CASES if c.id in only]
    return [c for c in CASES if all_ or c.long == long]


def run_case(c: Case) -> dict[str, Any]:
    t0 = time.perf_counter()
    figures, quotes = c.compute()
    return {
        "what": c.what,
        "commands": list(c.commands),
        "long": c.long,
        "figures": json.loads(json.dumps(figures, default=float)),
        "quotes": quotes,
        "seconds": round(time.perf_counter() - t0, 1),  # printed, not stored
    }


def load() -> dict[str, Any]:
    if not EVIDENCE_JSON.exists():
        return {"cases": {}}
    return json.loads(EVIDENCE_JSON.read_text(encoding="utf-8"))


def flat(text: str) -> str:
    """Text with every run of whitespace as one space: a phrase may wrap anywhere on its page."""
    return " ".join(text.split())


def page_text(page: str) -> str:
    path = ROOT / page
    return flat(path.read_text(encoding="utf-8")) if path.exists() else ""


def missing_quotes(quotes: dict[str, list[str]]) -> list[str]:
    """The phrases that are not on their page, as ``page: phrase``."""
    return [f"{page}: {q!r}" for page, qs in quotes.items() for q in qs if flat(q) not in page_text(page)]


_NUMBER = re.compile(r"(?<![\w.])-?(?:\d{1,3}(?:,\d{3})+|\d+)(?:\.\d+)?(?:[eE][-+]?\d+)?")


def numbers(phrase: str) -> tuple[str, list[tuple[float, float]]]:
    """A phrase's skeleton (each number replaced by ``#``) and its numbers, each with the unit of its last printed
    digit (``0.0338`` -> 1e-4, ``68,840`` -> 1, ``2.5e-3`` -> 1e-4)."""
    found = []
    for m in _NUMBER.finditer(phrase):
        text = m.group(0).replace(",", "")
        mant, _, exp = text.lower().partition("e")
        decimals = len(mant.partition(".")[2])
        found.append((float(text), 10.0 ** (int(exp or 0) - decimals)))
    return _NUMBER.sub("#", phrase), found


def within(fresh: str, stored: str, rtol: float) -> bool:
    """The same phrase but for its numbers, each within one unit of its last printed digit (a last-bit
    difference can move a rounding) plus ``rtol`` of its size (docs/evidence.md, "Tolerances")."""
    (sk_f, nf), (sk_s, ns) = numbers(fresh), numbers(stored)
    if sk_f != sk_s or len(nf) != len(ns):
        return False
    pairs = zip(nf, ns, strict=True)
    return all(abs(a - b) <= 1.0001 * max(ua, ub) + rtol * max(abs(a), abs(b)) for (a, ua), (b, ub) in pairs)


def compare(
    case_id: str, stored: dict[str, Any] | None, fresh: dict[str, Any], rtol: float | Callable[[str], float] = 0.0
) -> list[str]:
    """What differs between a stored case and a fresh run of it: a fresh phrase that is neither stored nor
    :func:`within` tolerance (``rtol``: a number, or a phrase's own, :meth:`Case.tolerance`) of a stored phrase of
    its page, and whether it is on the page."""
    tol = rtol if callable(rtol) else (lambda _q: rtol)
    problems = []
    old = (stored or {}).get("quotes", {})
    for page, qs in fresh["quotes"].items():
        was = old.get(page, [])
        for q in qs:
            if q in was or any(within(q, w, tol(q)) for w in was):
                continue
            problems.append(f"{case_id}: {page}: the fresh run says {q!r}, not stored in docs/evidence.json")
            if flat(q) not in page_text(page):
                problems.append(f"{case_id}: not on the page: {page}: {q!r}")
    return problems


def perturb_starts(ulps: int) -> None:
    """Every flight of this process starts ``ulps`` units in the last place (of max(|x_j|, 1 m)) off on each
    position coordinate: a last-bit difference like the one another CPU's or C library's rounding makes, to
    measure which quoted figures such a difference can move, and how far (``--perturb``; docs/evidence.md)."""
    import numpy as np

    import blfquad.simulation.build as build

    original = build.pack

    def pack(*args, **kwargs):
        p = original(*args, **kwargs)
        for j in range(3):
            p.x0[j] += ulps * np.spacing(max(abs(p.x0[j]), 1.0))
        return p

    for name, mod in list(sys.modules.items()):
        if name.startswith("blfquad") and getattr(mod, "pack", None) is original:
            mod.pack = pack


def deviation(fresh: str, stored: list[str]) -> str:
    """How far a fresh phrase is from the nearest stored phrase of the same skeleton: its largest relative
    number difference beyond one unit of the last digit, or why it cannot be compared."""
    sk, nf = numbers(fresh)
    best = None
    for w in stored:
        sk_w, nw = numbers(w)
        if sk_w != sk or len(nw) != len(nf):
            continue
        pairs = zip(nf, nw, strict=True)
        rel = max((max(abs(a - b) - max(ua, ub), 0.0) / max(abs(a), abs(b), 1e-300) for (a, ua), (b, ub) in pairs),
                  default=0.0)  # fmt: skip
        best = rel if best is None else min(best, rel)
    return "no stored phrase of the same words" if best is None else f"largest relative difference {best:.2%}"


def render(doc: dict[str, Any]) -> str:
    """docs/evidence.md from docs/evidence.json."""
    lines = [
        "# Evidence: every quoted figure, from a fresh run",
        "",
        "Generated by `python scripts/evidence.py --write --long` from `docs/evidence.json`; do not edit. Each case",
        "flies what a page quotes; each phrase below is on that page, and `tests/test_evidence.py` fails when a fresh",
        "run renders a phrase differently (quick cases in the test suite, long ones with `make test-long`).",
        "Monte Carlo tables, the ftaqc-lag targets, the RotorPy cross-check, the fault table and timings come from",
        "their own scripts and are not listed here.",
        "",
        "## Tolerances",
        "",
        "A fresh phrase passes when it is the stored one, or the same words with each number within one unit of its",
        "last printed digit (another CPU or C library can round a function differently in the last bit, and a",
        "last-bit difference can move a rounding by one unit) plus the case's relative tolerance, 0 unless the case",
        "below names one. A case names one only where a figure is full-precision or near a bifurcation, with the",
        "measured spread that sets it: `python scripts/evidence.py --perturb N` flies every case with the start N",
        "last-place units off and prints how far each phrase moves. Why two machines differ at all:",
        "[Reproducibility](reproducibility.md).",
        "",
    ]
    tolerances = {c.id: c for c in CASES}
    for cid, c in doc["cases"].items():
        lines += [f"## `{cid}`{' (long)' if c['long'] else ''}", "", c["what"] + ".", ""]
        lines += ["```sh", *c["commands"], "```", ""]
        spec = tolerances.get(cid)
        if spec is not None and spec.rtol:
            lines += [f"Compared to a relative {spec.rtol:g} beyond the last digit.", ""]
        for pre, r, why in spec.chaotic if spec is not None else ():
            lines += [f"Phrases starting `{pre.strip()}` compared to a relative {r:g}: {why}.", ""]
        for page, qs in c["quotes"].items():
            lines.append(f"Quoted in `{page}`:")
            lines.append("")
            for q in qs:
                lines.append("- `" + " ".join(q.split()).replace("`", "'") + "`")
            lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--write", action="store_true", help="store the fresh figures: docs/evidence.json, evidence.md")
    ap.add_argument("--check", action="store_true", help="fail when a fresh phrase differs or is not on its page")
    ap.add_argument("--long", action="store_true", help="the long cases (the ablation) instead of the quick ones")
    ap.add_argument("--all", dest="all_", action="store_true", help="quick and long cases")
    ap.add_argument("--only", nargs="+", help="these case ids")
    ap.add_argument("--perturb", type=int, default=0, metavar="ULPS",
                    help="start every flight ULPS last-place units off and print how far each quoted phrase moves")
    a = ap.parse_args(argv)
    doc = load()
    if a.perturb:
        import blfquad  # noqa: F401  (the modules that import pack, before they are patched)
        import blfquad.analysis.ablate  # noqa: F401

        perturb_starts(a.perturb)
    problems: list[str] = []
    for c in selected(a.long, a.all_, a.only):
        fresh = run_case(c)
        print(f"{c.id}: {fresh['seconds']} s", file=sys.stderr)
        if a.perturb:
            was = doc["cases"].get(c.id, {}).get("quotes", {})
            for page, qs in fresh["quotes"].items():
                for q in (q for q in qs if q not in was.get(page, [])):
                    print(f"perturbed {a.perturb}: {c.id}: {page}: {q!r}: {deviation(q, was.get(page, []))}")
        if a.check:
            problems += compare(c.id, doc["cases"].get(c.id), fresh, c.tolerance)
        if a.write:
            doc["cases"][c.id] = {k: v for k, v in fresh.items() if k != "seconds"}
            png = getattr(c.compute, "png", None)
            if png is not None:
                (ROOT / "docs" / "img" / "ablation.png").write_bytes(png)
            if c.id == "trigger-sweep":
                sys.path.insert(0, str(ROOT / "scripts"))
                import trigger_sweep as ts

                ts.figure(fresh["figures"]["rows"], ROOT / "docs" / "img" / "trigger-sweep.png", "paper")
    if a.write:
        order = [c.id for c in CASES]
        doc["cases"] = {k: doc["cases"][k] for k in order if k in doc["cases"]}
        EVIDENCE_JSON.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
        EVIDENCE_MD.write_text(render(doc), encoding="utf-8")
        missing = [m for cid, c in doc["cases"].items() for m in missing_quotes(c["quotes"])]
        for m in missing:
            print(f"not on its page yet: {m}", file=sys.stderr)
    for p in problems:
        print(p, file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
