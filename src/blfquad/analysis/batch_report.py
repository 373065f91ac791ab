"""A batch's summary (summary.json) and figure (distributions.png), both computed from its runs.csv alone.

Statistics per metric are over the runs that have the metric (every flown run; ``invalid`` runs have none, and
``min_margin`` is absent where no barrier applies): mean and std (numpy, ddof = 0), median, p95 (numpy's
default linear percentile) and worst (the maximum; the minimum for ``min_margin``). The success rate is the
fraction of all the batch's runs with status ``ok``.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np

from blfquad.simulation.summary import LOWER_IS_WORSE, METRICS

STATUSES = ("ok", "constraint_violated", "diverged", "invalid")


def load_columns(csv_path: Path) -> tuple[np.ndarray, list[str], np.ndarray, dict[str, np.ndarray]]:
    """(run indices, statuses, samples, metric columns as float arrays with NaN where empty) of runs.csv.

    Streams the file into arrays: the memory is that of the numbers, not of the rows."""
    with csv_path.open(newline="") as fh:
        rows = csv.reader(fh)
        head = next(rows)
        col = {name: j for j, name in enumerate(head)}
        n = sum(1 for _ in rows)
    runs = np.empty(n, dtype=np.int64)
    samples = np.empty(n, dtype=np.int64)
    statuses: list[str] = [""] * n
    values = {m: np.empty(n) for m in METRICS}
    j_status, j_samples = col["status"], col["samples"]
    jm = [(m, col[m]) for m in METRICS]
    with csv_path.open(newline="") as fh:
        rows = csv.reader(fh)
        next(rows)
        for k, row in enumerate(rows):
            runs[k] = int(row[0])
            statuses[k] = row[j_status]
            samples[k] = int(row[j_samples])
            for m, j in jm:
                cell = row[j]
                values[m][k] = float(cell) if cell else np.nan
    return runs, statuses, samples, values


def stats(values: np.ndarray, lower_is_worse: bool) -> dict[str, Any]:
    """mean, std, median, p95, worst and n of the finite values."""
    v = values[np.isfinite(values)]
    if v.size == 0:
        return {"mean": None, "std": None, "median": None, "p95": None, "worst": None, "n": 0}
    return {
        "mean": float(np.mean(v)),
        "std": float(np.std(v)),
        "median": float(np.median(v)),
        "p95": float(np.percentile(v, 95)),
        "worst": float(np.min(v) if lower_is_worse else np.max(v)),
        "n": int(v.size),
    }


def summarize(csv_path: Path, total: int) -> dict[str, Any]:
    """The statistics part of summary.json from runs.csv (``total``: the batch's number of runs)."""
    _, statuses, samples, values = load_columns(csv_path)
    counts = {s: 0 for s in STATUSES}
    for s in statuses:
        counts[s] = counts.get(s, 0) + 1
    done = len(statuses)
    return {
        "runs": total,
        "runs_done": done,
        "success_rate": counts["ok"] / total if total else None,
        "success_rate_done": counts["ok"] / done if done else None,
        "status_counts": counts,
        "drone_steps": int(samples.sum()),
        "metrics": {m: stats(values[m], m in LOWER_IS_WORSE) for m in METRICS},
    }


COUNTS_AND_MARGINS = (
    "violations",
    "transmissions",
    "rotor_saturated_samples",
    "min_margin",
    "violations_raw",
    "min_margin_raw",
    *(f"transmissions_{k}" for k in range(1, 7)),
)
LINK_UNITS = {  # the link's figures (summary.METRICS), with their units
    "bits_per_transmission": " [bit]",
    "entropy_bits_per_transmission": " [bit]",
    "bits_per_s": " [bit/s]",
    "entropy_bits_per_s": " [bit/s]",
    "float_bits_per_s": " [bit/s]",
    # what the rotors were asked to do (summary.METRICS' act_*, simulation/actuation.py)
    "act_saturated_fraction": " [-]",
    "act_commands_outside_limits": " [count]",
    "act_rotor_tv_rate_n_per_s": " [N/s]",
    "act_u1_std": " [m/s^2]",
    "act_u1_hf_share": " [-]",
    "act_control_energy_n2s": " [N^2 s]",
}


def write_figure(csv_path: Path, path: Path, title: str = "") -> Path:
    """Histograms of every metric (MVTE and RMSVTE per axis, violations, margin, transmissions, saturation)
    and the status counts."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    _, statuses, _, values = load_columns(csv_path)
    panels = list(METRICS)
    nrows = -(-(len(panels) + 1) // 5)  # every metric and the status counts, five a row
    fig, axes = plt.subplots(nrows, 5, figsize=(16, 2.75 * nrows))
    for ax, m in zip(axes.flat, panels, strict=False):
        v = values[m][np.isfinite(values[m])]
        if v.size:
            lo, hi = float(v.min()), float(v.max())
            pad = 0.05 * max(abs(hi), 1.0) if hi - lo < 1e-9 * max(abs(hi), 1.0) else 0.0  # all (nearly) equal
            bins = min(50, max(5, int(np.sqrt(v.size))))
            ax.hist(v, bins=bins, range=(lo - pad, hi + pad), color="tab:blue", alpha=0.8)
            ax.axvline(np.median(v), color="k", lw=1, label="median")
            ax.axvline(np.percentile(v, 95), color="tab:red", lw=1, ls="--", label="p95")
        else:
            ax.text(0.5, 0.5, "no data", ha="center", va="center", transform=ax.transAxes)
        unit = (
            ""
            if m in COUNTS_AND_MARGINS
            else LINK_UNITS.get(m, " [m]" if m[0] in "xyz" else " [rad]")
        )
        ax.set_title(m + unit, fontsize=9)
        ax.tick_params(labelsize=7)
        ax.locator_params(axis="x", nbins=4)
        ax.ticklabel_format(axis="x", useOffset=False, style="sci", scilimits=(-3, 4))
    axes.flat[0].legend(fontsize=7)
    ax = axes.flat[len(panels)]
    counts = [sum(1 for s in statuses if s == k) for k in STATUSES]
    ax.bar(range(len(STATUSES)), counts, color=["tab:green", "tab:orange", "tab:red", "tab:gray"])
    ax.set_xticks(range(len(STATUSES)), ["ok", "violated", "diverged", "invalid"], fontsize=7)
    ax.set_title("status", fontsize=9)
    for ax in list(axes.flat)[len(panels) + 1 :]:
        ax.axis("off")
    fig.suptitle(f"{title}: distributions over {len(statuses)} runs", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
