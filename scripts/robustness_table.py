"""The robustness table: every controller over families of realistic cases, as Monte Carlo batches.

For each family (a preset, fixed overrides and ``--vary`` specs, the same draws for every controller: run i's
seed and draws depend only on the batch seed and i) and each controller, one ``blfquad batch`` is flown; the table
gives the share of runs with status ``ok`` (a start refused by a controller's initial-barrier check counts as not
ok), how many diverged, and the median and 95th percentile of the RMSVTE of the 3-D position error
(sqrt(RMSVTE_x^2 + RMSVTE_y^2 + RMSVTE_z^2), m) and of psi (rad) over the runs flown.

Usage: python scripts/robustness_table.py [--out DIR] [--runs-scale F] [--only FAMILY]
Writes DIR/robustness.json and DIR/robustness.md (default DIR = blfquad-out/robustness).
"""

from __future__ import annotations

import argparse
import csv
import json
import shutil
import time
from pathlib import Path

import numpy as np

from blfquad.simulation.batch import make_spec, run_batch

CONTROLLERS = ("ftaqc", "ftaqc-lag", "fls-pid", "pid", "se3")
FAMILIES = {
    # the realistic Monte Carlo study of the ftaqc-lag issue
    "realistic": dict(
        scenario="mocap",
        runs=300,
        sets=["duration_s=20", "nominal.mass=1.2"],
        vary=[
            "plant.motor_tau_s=uniform:0.005:0.03",
            "plant.mass=uniform:1.0:1.4",
            "disturbance.scale=uniform:0.5:2",
            "sensor.position_latency_s=uniform:0:0.015",
        ],
        what="mocap sensing, lag 5-30 ms, mass 1.0-1.4 kg (model 1.2), disturbance x0.5-2, latency 0-15 ms",
    ),
    # the same draws sensed by the flight stack: an IMU and the Kalman filter (issue 22, docs/sensing.md)
    "realistic-kalman": dict(
        scenario="mocap",
        runs=300,
        sets=["duration_s=20", "nominal.mass=1.2", 'sensor.estimator="kalman"'],
        vary=[
            "plant.motor_tau_s=uniform:0.005:0.03",
            "plant.mass=uniform:1.0:1.4",
            "disturbance.scale=uniform:0.5:2",
            "sensor.position_latency_s=uniform:0:0.015",
        ],
        what="the realistic family's draws with the IMU and the Kalman filter (sensor.estimator = kalman)",
    ),
    "rotor-lag": dict(
        scenario="paper",
        runs=100,
        sets=["duration_s=20"],
        vary=["plant.motor_tau_s=uniform:0:0.06"],
        what="rotor lag 0-60 ms, ideal sensing",
    ),
    "latency": dict(
        scenario="paper",
        runs=100,
        sets=["duration_s=20", 'sensor.kind="mocap"'],
        vary=["sensor.position_latency_s=uniform:0:0.03"],
        what="mocap sensing, position latency 0-30 ms (ftaqc-lag assumes 5 ms, the paper preset's nominal)",
    ),
    "start-offset": dict(
        scenario="paper",
        runs=100,
        sets=["duration_s=20"],
        vary=[
            "initial.position[0]=uniform:-0.5:0.5",
            "initial.position[1]=uniform:1.0:2.0",
            "initial.position[2]=uniform:1.5:2.5",
        ],
        what="start up to 0.5 m off the reference on each axis",
    ),
    "period": dict(
        scenario="paper",
        runs=100,
        sets=["duration_s=20"],
        vary=["reference.period_s=uniform:8:30"],
        what="reference period 8-30 s",
    ),
    "mass": dict(
        scenario="paper",
        runs=100,
        sets=["duration_s=20", "nominal.mass=1.2"],
        vary=["plant.mass=uniform:0.8:1.8"],
        what="true mass 0.8-1.8 kg against a 1.2 kg model",
    ),
}


def summarize(csv_path: Path) -> dict:
    with csv_path.open() as fh:
        rows = list(csv.DictReader(fh))
    flown = [r for r in rows if r["status"] != "invalid"]
    pos = np.array([np.sqrt(sum(float(r[f"{a}_rmsvte"]) ** 2 for a in "xyz")) for r in flown])
    psi = np.array([float(r["psi_rmsvte"]) for r in flown])

    def q(v, p):
        return float(np.percentile(v, p)) if v.size else None

    return {
        "runs": len(rows),
        "ok": sum(r["status"] == "ok" for r in rows),
        "ok_rate": sum(r["status"] == "ok" for r in rows) / len(rows),
        "diverged": sum(r["status"] == "diverged" for r in rows),
        "constraint_violated": sum(r["status"] == "constraint_violated" for r in rows),
        "invalid": len(rows) - len(flown),
        "pos_rmsvte_median": q(pos, 50),
        "pos_rmsvte_p95": q(pos, 95),
        "psi_rmsvte_median": q(psi, 50),
        "psi_rmsvte_p95": q(psi, 95),
    }


def markdown(doc: dict) -> str:
    lines = [
        "| family | controller | ok | diverged | position RMSVTE median / p95 [m] | psi RMSVTE median / p95 [rad] |",
        "|---|---|---|---|---|---|",
    ]
    for fam, per in doc["families"].items():
        for c, s in per["controllers"].items():
            def f(v):
                return "-" if v is None else f"{v:.4f}"

            lines.append(
                f"| {fam} | {c} | {100 * s['ok_rate']:.0f} % ({s['ok']}/{s['runs']}) | {s['diverged']} | "
                f"{f(s['pos_rmsvte_median'])} / {f(s['pos_rmsvte_p95'])} | "
                f"{f(s['psi_rmsvte_median'])} / {f(s['psi_rmsvte_p95'])} |"
            )
    lines.append("")
    lines += [f"- **{fam}**: {per['what']} ({per['runs']} runs, `{per['scenario']}`)" for fam, per in
              doc["families"].items()]
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("blfquad-out/robustness"))
    ap.add_argument("--runs-scale", type=float, default=1.0, help="multiply every family's run count")
    ap.add_argument("--only", action="append", help="fly only this family (repeatable)")
    args = ap.parse_args()
    doc: dict = {"seed": 1, "families": {}}
    t0 = time.perf_counter()
    for fam, spec in FAMILIES.items():
        if args.only and fam not in args.only:
            continue
        runs = max(1, int(round(spec["runs"] * args.runs_scale)))
        per = {"what": spec["what"], "scenario": spec["scenario"], "runs": runs, "sets": spec["sets"],
               "vary": spec["vary"], "controllers": {}}
        for c in CONTROLLERS:
            out = args.out / fam / c
            shutil.rmtree(out, ignore_errors=True)  # a fresh batch (an interrupted one would need --resume)
            bs = make_spec(spec["scenario"], c, runs, vary=spec["vary"], sets=spec["sets"], seed=1)
            run_batch(bs, out, figure=False)
            per["controllers"][c] = summarize(out / "runs.csv")
            s = per["controllers"][c]
            print(f"{fam:13s} {c:9s} ok {100 * s['ok_rate']:5.1f} %  diverged {s['diverged']:3d}  "
                  f"pos p50/p95 {s['pos_rmsvte_median']} / {s['pos_rmsvte_p95']}", flush=True)
        doc["families"][fam] = per
    doc["wall_time_s"] = time.perf_counter() - t0
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "robustness.json").write_text(json.dumps(doc, indent=2) + "\n")
    (args.out / "robustness.md").write_text(markdown(doc))
    print(markdown(doc))


if __name__ == "__main__":
    main()
