"""``blfquad reproduce``: the paper's experiment (Section 4) in simulation, Table 3 and Figures 2, 5-12.

Flies the ``paper`` preset with ``ftaqc`` (the proposed scheme) and ``fls-pid`` (the paper's baseline), and
``ftaqc-lag``, ``pid`` and ``se3`` for context, then writes table3.json, table3.md, fig02.png, fig05.png ..
fig12.png and each run's result.json and trajectory.parquet in a subfolder. The same five controllers then fly the
comparison on ``hardware-like``, on both tuned presets and on ``flight-stack`` (:data:`COMPARISONS`), with wins/8
for each. Theorem 1 in numbers (analysis/theorem.py: theorem1.json, theorem1.png) closes it, its table in
table3.md.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

from blfquad.analysis import figures as F
from blfquad.analysis.theorem import markdown_table, theorem1
from blfquad.simulation.result import Result, atomic_write
from blfquad.simulation.runner import resolve, simulate

# Table 3 of the paper (hardware experiment on the QDrone): MVTE and RMSVTE per state.
PAPER_TABLE3 = {
    "ftaqc": {
        "x": {"mvte": 0.1019, "rmsvte": 0.0422},
        "y": {"mvte": 0.1514, "rmsvte": 0.0748},
        "z": {"mvte": 0.1739, "rmsvte": 0.0945},
        "psi": {"mvte": 0.0959, "rmsvte": 0.0408},
    },
    "fls-pid": {
        "x": {"mvte": 0.1335, "rmsvte": 0.0632},
        "y": {"mvte": 0.1828, "rmsvte": 0.0996},
        "z": {"mvte": 0.2221, "rmsvte": 0.1246},
        "psi": {"mvte": 0.1086, "rmsvte": 0.0587},
    },
}
TABLE_AXES = ("x", "y", "z", "psi")
CONTROLLERS = ("ftaqc", "ftaqc-lag", "fls-pid", "pid", "se3")
# the comparison of Table 3 on the ideal plant and on a realistic one, untuned and with one tuning budget each
COMPARISONS = {
    "paper": "the `paper` preset: ideal rotors and sensing (Section 4, Tables 1-2, docs/derivation.md)",
    "hardware-like": "motion-capture sensing (10 ms latency), 20 ms rotor lag, vehicle 10 % heavier than the model",
    "paper-tuned": "`paper` with every controller's gains tuned on the ideal plant with one budget",
    "hardware-tuned": "`hardware-like` with every controller's gains tuned on it with one budget",
    "flight-stack": "`hardware-like`'s vehicle and motion capture with an IMU and a Kalman filter (docs/sensing.md)",
}


def wins_over_fls_pid(meas: dict, name: str) -> int:
    """How many of Table 3's eight numbers (MVTE and RMSVTE of x, y, z, psi) ``name`` has below fls-pid's."""
    return sum(meas[name][a][m] < meas["fls-pid"][a][m] for a in TABLE_AXES for m in ("mvte", "rmsvte"))


def comparison(results: dict[str, Result]) -> dict:
    """One scenario's Table 3 comparison: metrics, status, both barrier margins, and wins/8 against fls-pid."""
    meas = {n: {a: r.metrics[a] for a in TABLE_AXES} for n, r in results.items()}
    return {
        "measured": meas,
        "status": {n: r.status for n, r in results.items()},
        "violations": {n: r.constraints["violations"] for n, r in results.items()},
        "min_margin": {n: r.constraints["min_margin"] for n, r in results.items()},
        "min_margin_raw": {n: r.constraints["min_margin_raw"] for n, r in results.items()},
        "wins_vs_fls_pid": {n: wins_over_fls_pid(meas, n) for n in results if n != "fls-pid"},
        "actuation": {n: r.actuation for n, r in results.items()},
    }


def table3(results: dict[str, Result], others: dict[str, dict[str, Result]] | None = None) -> dict:
    """table3.json: the paper's values and the measured ones on the `paper` preset (they equal each run's
    result.json), then the same comparison on every scenario of :data:`COMPARISONS` (``comparisons``)."""
    doc = {
        "source": "Table 3 of the paper (hardware, QDrone) beside this simulation (paper preset)",
        "paper": PAPER_TABLE3,
        "measured": {n: {a: r.metrics[a] for a in TABLE_AXES} for n, r in results.items()},
        "status": {n: r.status for n, r in results.items()},
        "violations": {n: r.constraints["violations"] for n, r in results.items()},
        "transmissions": {n: r.transmissions for n, r in results.items()},
        "link": {n: r.link for n, r in results.items()},
        "actuation": {n: r.actuation for n, r in results.items()},
        "comparisons": {"paper": comparison(results)},
    }
    for scen, res in (others or {}).items():
        doc["comparisons"][scen] = comparison(res)
    if "paper-tuned" in doc["comparisons"]:  # the name earlier versions used
        doc["measured_equal_budget"] = doc["comparisons"]["paper-tuned"]["measured"]
        doc["status_equal_budget"] = doc["comparisons"]["paper-tuned"]["status"]
    return doc


def _rows(meas: dict, paper: dict | None) -> tuple[list[str], int]:
    lines, wins = [], 0
    extra = [c for c in CONTROLLERS if c not in ("ftaqc", "fls-pid") and c in meas]
    for a in TABLE_AXES:
        for m in ("mvte", "rmsvte"):
            mf, mb = meas["ftaqc"][a][m], meas["fls-pid"][a][m]
            wins += mf < mb
            cells = [a, m.upper()]
            if paper is not None:
                pf, pb = paper["ftaqc"][a][m], paper["fls-pid"][a][m]
                cells += [f"{pf:.4f}", f"{pb:.4f}", f"{pb - pf:+.4f} ({100 * (1 - pf / pb):+.0f} %)"]
            cells += [f"{mf:.4f}", f"{mb:.4f}", f"{mb - mf:+.4f} ({100 * (1 - mf / mb):+.0f} %)"]
            cells += [f"{meas[c][a][m]:.4f}" for c in extra]
            lines.append("| " + " | ".join(cells) + " |")
    return lines, wins


def _comparison_markdown(name: str, comp: dict) -> list[str]:
    meas = comp["measured"]
    names = [c for c in CONTROLLERS if c in meas]
    lines = [
        f"## `{name}`: {COMPARISONS.get(name, '')}",
        "",
        "| state | metric | " + " | ".join(names) + " |",
        "|---|---|" + "---|" * len(names),
    ]
    for a in TABLE_AXES:
        for m in ("mvte", "rmsvte"):
            lines.append(f"| {a} | {m.upper()} | " + " | ".join(f"{meas[c][a][m]:.4f}" for c in names) + " |")

    def margin(v):
        return "-" if v is None else f"{v:.3f}"

    lines += [
        "| status | | " + " | ".join(comp["status"][c] for c in names) + " |",
        "| barrier margin (compensated / raw) | | "
        + " | ".join(f"{margin(comp['min_margin'][c])} / {margin(comp['min_margin_raw'][c])}" for c in names)
        + " |",
        "| wins over fls-pid (of 8) | | "
        + " | ".join("-" if c == "fls-pid" else str(comp["wins_vs_fls_pid"][c]) for c in names)
        + " |",
        "",
    ]
    if comp.get("actuation"):
        lines += actuation_markdown(comp["actuation"], names)
    return lines


ACTUATION_ROWS = (  # result.json's actuation figures as reproduce's table shows them (simulation/actuation.py)
    ("saturated_samples", "saturated rotor samples", ",d"),
    ("commands_outside_limits", "rotor commands outside [0, f_max]", ",d"),
    ("rotor_tv_rate_n_per_s", "rotor total-variation rate [N/s]", ".1f"),
    ("u1_std", "U1 std [m/s^2]", ".3f"),
    ("u1_hf_share", "U1 variance above 5 Hz", ".0%"),
    ("control_energy_n2s", "control energy [N^2 s]", ",.0f"),
)


CONSOLE_LABELS = {  # the actuation rows' labels in an 80-column console (the markdown keeps the long ones)
    "saturated_samples": "saturated samples",
    "commands_outside_limits": "outside [0, f_max]",
    "rotor_tv_rate_n_per_s": "rotor TV rate [N/s]",
    "u1_std": "U1 std [m/s^2]",
    "u1_hf_share": "U1 var. > 5 Hz",
    "control_energy_n2s": "energy [N^2 s]",
}


def console_tables(doc: dict) -> list:
    """What ``blfquad reproduce`` prints of table3.json's document, each fitting an 80-column terminal without a
    wrapped or cut cell: Table 3 as two tables (MVTE, RMSVTE), one row per source (the paper's two hardware
    controllers, then each simulated one, ``ftaqc-lag`` whole) and one column per state, then the actuation
    table (one column per controller)."""
    from rich import box
    from rich.markup import escape
    from rich.table import Table

    meas = doc["measured"]
    sources = [(f"paper {c}", PAPER_TABLE3[c]) for c in ("ftaqc", "fls-pid")]
    sources += [(f"sim {c}", meas[c]) for c in meas]
    out: list = []
    for metric, title in (("mvte", "Table 3, MVTE [m, rad]"), ("rmsvte", "Table 3, RMSVTE [m, rad]")):
        tab = Table(title=escape(title), box=box.SIMPLE_HEAD, pad_edge=False, show_edge=False)
        tab.add_column("", no_wrap=True)
        for a in TABLE_AXES:
            tab.add_column(a, justify="right", no_wrap=True)
        for label, values in sources:
            tab.add_row(label, *(f"{values[a][metric]:.4f}" for a in TABLE_AXES))
        out.append(tab)
    act = doc.get("actuation") or {}
    if act:
        title = "What the rotors were asked to do (paper, from 2 s; result.json actuation)"
        acts = Table(title=escape(title), box=box.SIMPLE_HEAD, pad_edge=False, show_edge=False)
        acts.add_column("", no_wrap=True)
        for c in act:
            acts.add_column(c, justify="right", no_wrap=True)
        for key, _, fmt in ACTUATION_ROWS:
            cells = ("-" if act[c].get(key) is None else format(act[c][key], fmt) for c in act)
            acts.add_row(escape(CONSOLE_LABELS[key]), *cells)
        out.append(acts)
    return out


def actuation_markdown(act: dict, names: list[str]) -> list[str]:
    """What the rotors were asked to do, per controller (from 2 s on; saturation over the whole flight)."""
    cols = [c for c in names if c in act and act[c]]
    lines = ["Actuation (from 2 s on; saturation over the whole flight; result.json's `actuation`):", ""]
    lines += ["| | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols)]
    for key, label, fmt in ACTUATION_ROWS:
        cells = ["-" if act[c].get(key) is None else format(act[c][key], fmt) for c in cols]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return [*lines, ""]


def link_markdown(link: dict) -> list[str]:
    """The cost of communication of each controller on the `paper` preset (result.json's ``quantizer``)."""
    names = [c for c in CONTROLLERS if c in link]
    lines = [
        "# The link from controller to vehicle (`paper` preset)",
        "",
        "What the quantizer sends: per channel its transmissions (changes of level), then bits per transmission of a",
        "fixed-length index code over the levels in use and, as a lower bound, the entropy of the transmitted",
        "levels, and bits per second of flight against 32-bit floats sent at the control rate.",
        "",
        "| | " + " | ".join(names) + " |",
        "|---|" + "---|" * len(names),
    ]
    chans = list(link[names[0]]["channels"]) if names else []
    for ch in chans:
        cells = []
        for c in names:
            per = link[c]["channels"].get(ch)
            cells.append("-" if per is None else f"{per['transmissions']:,} ({per['levels']} levels)")
        lines.append(f"| transmissions {ch} | " + " | ".join(cells) + " |")

    def cell(c: str, key: str, fmt: str) -> str:
        v = link[c].get(key)
        return "-" if v is None else format(v, fmt)

    for key, label, fmt in (
        ("bits_per_transmission", "bits per transmission (fixed-length)", ".2f"),
        ("entropy_bits_per_transmission", "bits per transmission (entropy)", ".2f"),
        ("bits_per_s", "bit/s (fixed-length)", ",.0f"),
        ("entropy_bits_per_s", "bit/s (entropy)", ",.0f"),
        ("every_sample_bits_per_s", "bit/s (index every sample)", ",.0f"),
        ("float_bits_per_s", "bit/s (32-bit floats every sample)", ",.0f"),
    ):
        lines.append(f"| {label} | " + " | ".join(cell(c, key, fmt) for c in names) + " |")
    lines.append(
        "| floats / fixed-length | "
        + " | ".join(
            "-" if not link[c].get("bits_per_s") else f"{link[c]['float_bits_per_s'] / link[c]['bits_per_s']:.1f}x"
            for c in names
        )
        + " |"
    )
    return [*lines, ""]


def table3_markdown(doc: dict) -> str:
    """table3.md: measured beside the paper, ftaqc's improvement over fls-pid per metric, then the comparison
    on every scenario with wins/8 for each controller."""
    meas, paper = doc["measured"], doc["paper"]
    extra = [c for c in CONTROLLERS if c not in ("ftaqc", "fls-pid") and c in meas]
    lines = [
        "# Table 3: MVTE and RMSVTE (m for x, y, z; rad for psi)",
        "",
        "Paper: hardware experiment on the QDrone (Table 3). Measured: this simulation of the `paper` preset",
        "(Section 4 reference and disturbances, Tables 1-2, the documented changes of docs/derivation.md).",
        "MVTE and RMSVTE count every sample from t = 0, the start transient included.",
        "",
        "| state | metric | paper ftaqc | paper FLS-PID | paper improvement | measured ftaqc | measured fls-pid"
        " | measured improvement | " + " | ".join(f"measured {c}" for c in extra) + " |",
        "|---|---|---|---|---|---|---|---|" + "---|" * len(extra),
    ]
    rows, wins = _rows(meas, paper)
    lines += rows
    lines += [
        "",
        "Improvement = FLS-PID minus ftaqc (positive: ftaqc better), and in percent of FLS-PID.",
        f"ftaqc beats fls-pid on {wins} of 8 measured numbers (the paper reports 8 of 8).",
        "",
        "Status: "
        + ", ".join(f"{n} {s}" for n, s in doc["status"].items())
        + "; barrier violations: "
        + ", ".join(f"{n} {v}" for n, v in doc["violations"].items())
        + "; transmissions: "
        + ", ".join(f"{n} {v}" for n, v in doc["transmissions"].items())
        + ".",
        "",
        "# The same comparison on the ideal and on a realistic plant, untuned and with one tuning budget",
        "",
        "Tuned presets: scripts/tune_equal_budget.py gives every controller the same budget (40 random + 10 local",
        "trials over its gain groups, factors in [1/2, 2]; objective: sum of RMSVTE / Table 3 FLS-PID RMSVTE over",
        "x, y, z, psi; a flight that is not `ok` scores infinity), on the ideal plant (`paper-tuned`) and on",
        "`hardware-like` (`hardware-tuned`). Gains tuned on the ideal plant are not a recommendation for hardware.",
        "",
    ]
    for name, comp in doc["comparisons"].items():
        lines += _comparison_markdown(name, comp)
    if doc.get("link"):
        lines += link_markdown(doc["link"])
    if doc.get("theorem1"):
        lines += theorem_markdown(doc["theorem1"])
    return "\n".join(lines)


THEOREM_KEYS = ("beta", "Gamma", "w_star", "c", "c_rederived", "Y", "Y_terms", "V0", "inequality_holds_fraction")


def theorem_summary(doc: dict) -> dict:
    """What table3.json keeps of theorem1.json: the constants, the residual set per channel (without the grids),
    T_r at the chosen beta and Gamma, the fractions where eq. 55 and eq. 45 hold."""
    out = {k: doc[k] for k in THEOREM_KEYS}
    out["T_r"] = doc["T_r"]["at_beta_Gamma"]
    out["residual_set"] = {k: v for k, v in doc["residual_set"].items() if k != "bound_grid"}
    out["linear_form_holds_fraction"] = doc["linear_form"]["holds_fraction"]
    out["scenario"], out["status"] = doc["scenario"], doc["status"]
    return out


def theorem_markdown(summary: dict) -> list[str]:
    """table3.md's section: Theorem 1's constants and what they promise beside the flight (docs/theorem1.md)."""
    doc = {
        **summary,
        "T_r": {"at_beta_Gamma": summary["T_r"]},
        "linear_form": {"holds_fraction": summary["linear_form_holds_fraction"]},
    }
    return [
        "# Theorem 1 in numbers (`paper` preset, ftaqc; eqs. 52-58, docs/theorem1.md)",
        "",
        *markdown_table(doc),
        "",
    ]


# engines a second process loads (or compiles, on an empty cache) while this one compiles ftaqc's and fls-pid's
ELSEWHERE = ("ftaqc-lag", "pid", "se3")
_WARM = """
import sys
import blfquad
for name in sys.argv[1:]:
    blfquad.simulate("paper", name, sets=["duration_s=0.01"], log=False)
    print(name, flush=True)
"""


class EngineWarmer:
    """A second process that loads the engines of ``names`` in order (compiling them into the shared cache when it
    is empty) and says each one it has: on a cold cache the two cores compile at once, and this process then
    loads what the other compiled (numba writes its cache files whole, by rename; the machine code is the same
    whoever compiles it). Nothing is started on a one-core machine; a helper that fails only costs the time."""

    def __init__(self, names: tuple[str, ...]) -> None:
        self.ready: set[str] = set()
        self.proc = None
        if (os.cpu_count() or 1) > 1:
            try:
                self.proc = subprocess.Popen(
                    [sys.executable, "-c", _WARM, *names],
                    stdout=subprocess.PIPE,  # its "compiling the ... engine" lines go to our stderr, as ours do
                    text=True,
                )
            except OSError:
                self.proc = None

    def wait_for(self, name: str) -> None:
        """Return once the helper has loaded ``name``'s engine (or has ended)."""
        while self.proc is not None and self.proc.stdout is not None and name not in self.ready:
            line = self.proc.stdout.readline()
            if not line:
                break
            self.ready.add(line.strip())

    def close(self) -> None:
        if self.proc is not None:
            try:
                self.proc.wait(timeout=600)
            except subprocess.TimeoutExpired:
                self.proc.kill()
            if self.proc.stdout is not None:
                self.proc.stdout.close()


def reproduce(out: Path, sets: list[str] | None = None, progress: Callable[[str], None] | None = None) -> dict:
    """Run the experiment and write every file; returns table3.json's document plus the file list."""
    say = progress or (lambda s: None)
    out.mkdir(parents=True, exist_ok=True)
    results: dict[str, Result] = {}
    t0 = time.perf_counter()
    warmer = EngineWarmer(ELSEWHERE)
    try:
        for name in CONTROLLERS:
            if name in ELSEWHERE:
                warmer.wait_for(name)
            say(f"flying paper / {name}")
            r = simulate("paper", name, sets=sets or [])
            r.write(out / name)
            results[name] = r
    finally:
        warmer.close()
    others: dict[str, dict[str, Result]] = {}
    for scen in COMPARISONS:
        if scen == "paper":
            continue
        others[scen] = {}
        for name in CONTROLLERS:
            say(f"flying {scen} / {name}")
            others[scen][name] = simulate(scen, name, sets=sets or [], log=False)
    doc = table3(results, others)
    say("Theorem 1 in numbers (paper / ftaqc on the Python loop)")
    thm = theorem1(*resolve("paper", "ftaqc", sets or []), out)
    doc["theorem1"] = theorem_summary(thm)
    files = [out / "table3.json", out / "table3.md", *map(Path, thm["files"])]
    atomic_write(files[0], (json.dumps(doc, indent=2) + "\n").encode())
    atomic_write(files[1], table3_markdown(doc).encode())
    pair = {"ftaqc": results["ftaqc"], "fls-pid": results["fls-pid"]}
    figs = {
        "fig02.png": lambda p: F.fig_boundaries(results["ftaqc"], p),
        "fig05.png": lambda p: F.fig_path3d(pair, p),
        "fig06.png": lambda p: F.fig_tracking_position(pair, p),
        "fig07.png": lambda p: F.fig_tracking_attitude(pair, p),
        "fig08.png": lambda p: F.fig_errors_position(pair, p),
        "fig09.png": lambda p: F.fig_errors_attitude(pair, p),
        "fig10.png": lambda p: F.fig_barrier_position(results["ftaqc"], p),
        "fig11.png": lambda p: F.fig_barrier_attitude(results["ftaqc"], p),
        "fig12.png": lambda p: F.fig_inputs(pair, p),
    }
    for fname, make in figs.items():
        say(f"drawing {fname}")
        make(out / fname)
        files.append(out / fname)
    doc["files"] = [str(f) for f in files]
    doc["wall_time_s"] = time.perf_counter() - t0
    return doc
