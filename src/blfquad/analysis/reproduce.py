"""``blfquad reproduce``: the paper's experiment (Section 4) in simulation, Table 3 and Figures 2, 5-12.

Flies the ``paper`` preset with ``ftaqc`` (the proposed scheme) and ``fls-pid`` (the paper's baseline), and
``pid`` for context, then writes table3.json, table3.md, fig02.png, fig05.png .. fig12.png and each run's
result.json and trajectory.csv in a subfolder.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

from blfquad.analysis import figures as F
from blfquad.simulation.result import Result, atomic_write
from blfquad.simulation.runner import simulate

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
CONTROLLERS = ("ftaqc", "fls-pid", "pid")


def table3(results: dict[str, Result], tuned: dict[str, Result] | None = None) -> dict:
    """table3.json: the paper's values and the measured ones (the latter equal each run's result.json).
    ``measured_equal_budget`` holds the same flights with every controller's gains tuned with one budget
    (preset ``paper-tuned``, scripts/tune_equal_budget.py)."""
    doc = {
        "source": "Table 3 of the paper (hardware, QDrone) beside this simulation (paper preset)",
        "paper": PAPER_TABLE3,
        "measured": {n: {a: r.metrics[a] for a in TABLE_AXES} for n, r in results.items()},
        "status": {n: r.status for n, r in results.items()},
        "violations": {n: r.constraints["violations"] for n, r in results.items()},
        "transmissions": {n: r.transmissions for n, r in results.items()},
    }
    if tuned:
        doc["measured_equal_budget"] = {n: {a: r.metrics[a] for a in TABLE_AXES} for n, r in tuned.items()}
        doc["status_equal_budget"] = {n: r.status for n, r in tuned.items()}
    return doc


def _rows(meas: dict, paper: dict | None) -> tuple[list[str], int]:
    lines, wins = [], 0
    for a in TABLE_AXES:
        for m in ("mvte", "rmsvte"):
            mf, mb = meas["ftaqc"][a][m], meas["fls-pid"][a][m]
            wins += mf < mb
            mp = meas.get("pid", {}).get(a, {}).get(m)
            pid_cell = f"{mp:.4f}" if mp is not None else "-"
            cells = [a, m.upper()]
            if paper is not None:
                pf, pb = paper["ftaqc"][a][m], paper["fls-pid"][a][m]
                cells += [f"{pf:.4f}", f"{pb:.4f}", f"{pb - pf:+.4f} ({100 * (1 - pf / pb):+.0f} %)"]
            cells += [f"{mf:.4f}", f"{mb:.4f}", f"{mb - mf:+.4f} ({100 * (1 - mf / mb):+.0f} %)", pid_cell]
            lines.append("| " + " | ".join(cells) + " |")
    return lines, wins


def table3_markdown(doc: dict) -> str:
    """table3.md: measured beside the paper, and ftaqc's improvement over fls-pid per metric."""
    meas, paper = doc["measured"], doc["paper"]
    lines = [
        "# Table 3: MVTE and RMSVTE (m for x, y, z; rad for psi)",
        "",
        "Paper: hardware experiment on the QDrone (Table 3). Measured: this simulation of the `paper` preset",
        "(Section 4 reference and disturbances, Tables 1-2, the documented changes of docs/derivation.md).",
        "",
        "| state | metric | paper ftaqc | paper FLS-PID | paper improvement | measured ftaqc | measured fls-pid"
        " | measured improvement | measured pid (context) |",
        "|---|---|---|---|---|---|---|---|---|",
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
    ]
    if "measured_equal_budget" in doc:
        rows, wins_t = _rows(doc["measured_equal_budget"], None)
        lines += [
            "## The same flights with every controller tuned on one budget",
            "",
            "Preset `paper-tuned` (scripts/tune_equal_budget.py): each controller's gains searched with the same",
            "budget (40 random + 10 local trials over six gain groups, factors in [1/2, 2]; objective: sum of",
            "RMSVTE / Table 3 FLS-PID RMSVTE over x, y, z, psi). On an ideal simulated plant higher gains win, so",
            "these gains are not a recommendation for hardware; they test whether the ranking survives tuning.",
            "",
            "| state | metric | ftaqc | fls-pid | improvement | pid (context) |",
            "|---|---|---|---|---|---|",
            *rows,
            "",
            f"Tuned: ftaqc beats fls-pid on {wins_t} of 8 numbers. Status: "
            + ", ".join(f"{n} {s}" for n, s in doc["status_equal_budget"].items())
            + ".",
            "",
        ]
    return "\n".join(lines)


def reproduce(out: Path, sets: list[str] | None = None, progress: Callable[[str], None] | None = None) -> dict:
    """Run the experiment and write every file; returns table3.json's document plus the file list."""
    say = progress or (lambda s: None)
    out.mkdir(parents=True, exist_ok=True)
    results: dict[str, Result] = {}
    t0 = time.perf_counter()
    for name in CONTROLLERS:
        say(f"flying paper / {name}")
        r = simulate("paper", name, sets=sets or [])
        r.write(out / name)
        results[name] = r
    tuned: dict[str, Result] = {}
    for name in CONTROLLERS:
        say(f"flying paper-tuned / {name}")
        tuned[name] = simulate("paper-tuned", name, sets=sets or [], log=False)
    doc = table3(results, tuned)
    files = [out / "table3.json", out / "table3.md"]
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
