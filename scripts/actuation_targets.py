"""The targets of the actuation issue (a version of ftaqc-lag a vehicle would accept), for every controller on
today's code: chatter, saturation and divergence, on the ideal and realistic plants. Prints the figures and writes
DIR/targets.json and DIR/targets.md (``--docs``: also docs/actuation-targets.md, which the docs quote).

Cases (every controller on the same cases and draws):
- **chatter**: the `paper` and `hardware-like` presets, 60 s: result.json's ``actuation`` figures (rotor
  total-variation rate, U1 std and its share above 5 Hz, saturated samples, commands outside [0, f_max]) and the
  transmissions;
- **Monte Carlo**: ``--runs`` (500) flights of 20 s of the `mocap` preset with the rotor lag 5-60 ms, the true mass
  0.9-1.6 kg (model 1.2), the disturbance x0.5-3, the position latency 0-30 ms, the spin-down lag 5-60 ms and the
  lag on the thrust or on the rotor speed drawn (:data:`MC_VARY`; ``--mc-extra`` adds draws): the share of runs ok
  (status ok, no raw or compensated violation), the diverged runs and the runs that saturated a rotor at least once;
- **grids**: 20-s flights of `paper` at a rotor lag of 120 and 150 ms, `mocap` at a position latency of 40, 60
  and 80 ms, `paper` at a reference period of 5 s and with the disturbance x20, a light vehicle (1.0 kg
  against 1.2) with 20 ms of latency, `hardware-like` with a 20-ms transport delay of the commands, and two
  mid-flight disturbances on `paper` (a gust and a step at 10 s): the status of each;
- **lag x latency**: `mocap` at rotor lags of 30, 60, 90 ms and latencies of 0, 20, 40 ms, three noise seeds each;
- **kept**: the ideal plant's RMSVTE (x, y, z against ftaqc's, psi against pid's), the 8-s period and a start
  0.5 m off, 60 s.

Columns: the registered controllers, and ftaqc-lag with keys undone (:data:`VARIANTS`): ``ftaqc-lag (before)`` is
today's ftaqc-lag with the four changes of the actuation issue undone; ``--ablation`` flies ftaqc-lag with each one
undone alone, the off-by-default options switched on, ftaqc reduced to ftaqc plus the governor, and se3
(docs/actuation-ablation.md).

Usage: python scripts/actuation_targets.py [--out DIR] [--runs 500] [--seed 21] [--docs] [--ablation]
       [--controllers a,b] [--mc-extra K=SPEC]
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CONTROLLERS = ("ftaqc-lag", "ftaqc-lag (before)", "ftaqc", "se3", "pid", "fls-pid")
_L = "controller.ftaqc-lag."
BEFORE = [f"{_L}actuator_filter_wn=150", f"{_L}rate_bandwidth=[10.0,10.0,60.0,120.0,120.0,200.0]",
          f"{_L}rotor_allocation=false", f"{_L}barrier_floor=1e-9"]  # fmt: skip
# a column: a controller flown with extra keys (today's code throughout: the design before the actuation issue is
# today's ftaqc-lag with its four changes undone; the ablation undoes one at a time)
# ftaqc-lag reduced to ftaqc plus the start-up governor: ftaqc's gains, no actuator step (tau_n = 0), no
# predictor, eq. 37's own delta, no allocation, ftaqc's floor (control/ftaqc_lag.py: with all of it off it is ftaqc)
GOVERNOR_ONLY = [f"{_L}k1=[3.0,3.0,3.0,2.0,2.0,1.5]", f"{_L}k2=[2.0,2.0,2.5,2.0,2.0,1.5]",
                 f"{_L}gamma=[6.0,6.0,6.0,6.0,6.0,6.0]", f"{_L}rate_bandwidth=[0.0,0.0,0.0,0.0,0.0,0.0]",
                 f"{_L}phi2_scale=[1.0,1.0,1.0,1.0,1.0,1.0]", f"{_L}predictor=false", "nominal.motor_tau_s=0",
                 "nominal.sensing_delay_s=0", f"{_L}rotor_allocation=false", f"{_L}barrier_floor=1e-9"]  # fmt: skip
VARIANTS: dict[str, tuple[str, list[str]]] = {
    "ftaqc-lag (before)": ("ftaqc-lag", BEFORE),
    "ftaqc + governor only": ("ftaqc-lag", GOVERNOR_ONLY),
    "without allocation": ("ftaqc-lag", [f"{_L}rotor_allocation=false"]),
    "without barrier floor": ("ftaqc-lag", [f"{_L}barrier_floor=1e-9"]),
    "actuator filter 150 rad/s": ("ftaqc-lag", [f"{_L}actuator_filter_wn=150"]),
    "x, y rate loops 10 rad/s": ("ftaqc-lag", [f"{_L}rate_bandwidth=[10.0,10.0,60.0,120.0,120.0,200.0]"]),
    "with the K h floor 0.5": ("ftaqc-lag", [f"{_L}kh_max=0.5"]),
    "certainty-equivalent x, y, z": ("ftaqc-lag", [f"{_L}certainty=[true,true,true,false,false,false]",
                                                   f"{_L}bias_gain=[2.0,2.0,2.0,0.0,0.0,0.0]"]),  # fmt: skip
    # item 11 (off in the presets): the tilt of eqs. 49-50 against g + z_d'' (T_m 1 us: at once), or a slow m / m_n
    "with item 11's tilt on g + z_d''": ("ftaqc-lag", [f"{_L}mass_ratio_s=1e-6"]),
    "with item 11, T_m 2 s": ("ftaqc-lag", [f"{_L}mass_ratio_s=2.0"]),
    # item 12 (off in the presets): Farrell's magnitude- and rate-limited actuator filter, with the allocation and
    # instead of it
    "with Farrell's filter": ("ftaqc-lag", [f"{_L}actuator_limits=true"]),
    "Farrell's filter, no allocation": ("ftaqc-lag", [f"{_L}actuator_limits=true", f"{_L}rotor_allocation=false"]),
    # what the theorem's necessary condition asks (docs/actuation.md): delta_max 0.1 on x, y; and K h <= 0.5 too
    "delta_max 0.1 on x, y": ("ftaqc-lag", [f"{_L}delta_max=[0.1,0.1,0.1,0.1,0.1,0.1]"]),
    "delta_max 0.1 and K h 0.5": ("ftaqc-lag", [f"{_L}delta_max=[0.1,0.1,0.1,0.1,0.1,0.1]", f"{_L}kh_max=0.5"]),
}
ABLATION = ("ftaqc-lag", *(k for k in VARIANTS if k != "ftaqc-lag (before)"), "ftaqc-lag (before)", "se3")


def resolve_column(column: str) -> tuple[str, list[str]]:
    """(controller, extra keys) of a column: a registered controller or a :data:`VARIANTS` label."""
    return VARIANTS.get(column, (column, []))
MC_VARY = [
    "plant.motor_tau_s=uniform:0.005:0.06",
    "plant.mass=uniform:0.9:1.6",
    "disturbance.scale=uniform:0.5:3",
    "sensor.position_latency_s=uniform:0:0.03",
    # the actuators unlike the controllers' model (plant options): a spin-down of its own, the lag on the speed, a
    # transport delay of the commands (whole control periods)
    "plant.motor_tau_down_s=uniform:0.005:0.06",
    'plant.motor_lag_on=choice:"thrust","speed"',
    "plant.command_delay_s=choice:0,0.002,0.005,0.01",
]
GRIDS = {
    "lag 120 ms": ("paper", ["plant.motor_tau_s=0.12"]),
    "lag 150 ms": ("paper", ["plant.motor_tau_s=0.15"]),
    "latency 40 ms": ("mocap", ["sensor.position_latency_s=0.04"]),
    "latency 60 ms": ("mocap", ["sensor.position_latency_s=0.06"]),
    "latency 80 ms": ("mocap", ["sensor.position_latency_s=0.08"]),
    "period 5 s": ("paper", ["reference.period_s=5"]),
    "disturbance x20": ("paper", ["disturbance.scale=20"]),
    "light 1.0 kg, latency 20 ms": ("mocap", ["plant.mass=1.0", "sensor.position_latency_s=0.02"]),
    "command delay 20 ms": ("hardware-like", ["plant.command_delay_s=0.02"]),
    # mid-flight, where a start-up governor cannot help: a 1-s gust and a step of force and moment at 10 s
    "gust 4 m/s^2 at 10 s": ("paper", ['disturbance.kind="gust"', "disturbance.gust=[4.0,0.0,2.0]",
                                       "disturbance.gust_time_s=10"]),
    "step at 10 s": ("paper", ['disturbance.kind="step"', "disturbance.step=[2.0,0.0,1.0,0.0,2.0,0.0]",
                               "disturbance.step_time_s=10"]),
}
# lag x latency on `mocap`, each cell with three noise seeds (20 s)
LAG_LATENCY = [(lag, lat) for lag in (0.03, 0.06, 0.09) for lat in (0.0, 0.02, 0.04)]
NOISE_SEEDS = (0, 1, 2)
AXES4 = ("x", "y", "z", "psi")
TITLE = "Actuation: chatter, saturation, divergence (every controller, today's code)"


def flight(scenario: str, column: str, sets: list[str]) -> dict:
    import blfquad
    from blfquad.errors import ConfigError

    controller, extra = resolve_column(column)
    try:
        r = blfquad.simulate(scenario, controller, sets=[*sets, *extra], log=False)
    except ConfigError as exc:  # a refused start is a result too
        return {"status": "refused", "detail": str(exc)}
    c = r.constraints
    return {
        "status": r.status,
        "status_time_s": r.status_time_s,
        "ok": r.status == "ok" and c["violations"] == 0 and c["violations_raw"] == 0,
        "min_margin_raw": c["min_margin_raw"],
        "rmsvte": {a: r.metrics[a]["rmsvte"] for a in AXES4},
        "transmissions": r.transmissions,
        "actuation": r.actuation,
    }


def monte_carlo(column: str, runs: int, extra: list[str], out: Path, seed: int) -> dict:
    import csv

    from blfquad.simulation.batch import make_spec, run_batch

    controller, sets = resolve_column(column)
    where = out / "mc" / column.replace(" ", "_").replace(",", "").replace("/", "_")
    shutil.rmtree(where, ignore_errors=True)
    spec = make_spec("mocap", controller, runs, vary=[*MC_VARY, *extra], sets=["duration_s=20", *sets], seed=seed)
    run_batch(spec, where, figure=False)
    with (where / "runs.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))

    def ok(r: dict) -> bool:
        return r["status"] == "ok" and r["violations"] == "0" and r["violations_raw"] == "0"

    return {
        "runs": len(rows),
        "ok": sum(ok(r) for r in rows),
        "diverged": sum(r["status"] == "diverged" for r in rows),
        "violated": sum(r["status"] == "constraint_violated" for r in rows),
        "saturated_runs": sum(int(r["rotor_saturated_samples"] or 0) > 0 for r in rows),
        "tv_rate_median": _median([float(r["act_rotor_tv_rate_n_per_s"]) for r in rows
                                   if r["act_rotor_tv_rate_n_per_s"]]),  # fmt: skip
    }


def _median(v: list[float]) -> float | None:
    if not v:
        return None
    v = sorted(v)
    n = len(v)
    return v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2])


def collect(controllers: list[str], runs: int, extra: list[str], out: Path, seed: int) -> dict:
    doc: dict = {"controllers": controllers, "mc_vary": [*MC_VARY, *extra], "mc_runs": runs, "mc_seed": seed}
    doc["variants"] = {c: VARIANTS[c][1] for c in controllers if c in VARIANTS}
    doc["chatter"] = {p: {c: flight(p, c, []) for c in controllers} for p in ("paper", "hardware-like")}
    print("chatter done", flush=True)
    doc["grids"] = {name: {c: flight(s, c, [*sets, "duration_s=20"]) for c in controllers}
                    for name, (s, sets) in GRIDS.items()}  # fmt: skip
    doc["lag_latency"] = {
        f"lag {1000 * lag:.0f} ms, latency {1000 * lat:.0f} ms": {
            c: [flight("mocap", c, [f"plant.motor_tau_s={lag}", f"sensor.position_latency_s={lat}", f"seed={s}",
                                    "duration_s=20"]) for s in NOISE_SEEDS]
            for c in controllers
        }
        for lag, lat in LAG_LATENCY
    }  # fmt: skip
    print("grids done", flush=True)
    doc["kept"] = {
        "period 8 s": {c: flight("paper", c, ["reference.period_s=8"]) for c in controllers},
        "start 0.5 m off": {c: flight("paper", c, ["initial.position=[0.5,1.5,2.0]"]) for c in controllers},
    }
    doc["mc"] = {}
    for c in controllers:
        t0 = time.perf_counter()
        doc["mc"][c] = monte_carlo(c, runs, extra, out, seed)
        m = doc["mc"][c]
        print(f"mc {c}: ok {m['ok']}/{m['runs']}, diverged {m['diverged']}, saturated runs {m['saturated_runs']}"
              f" ({time.perf_counter() - t0:.0f} s)", flush=True)  # fmt: skip
    return doc


def _fmt(v, f: str) -> str:
    return "-" if v is None else format(v, f)


def markdown(doc: dict) -> str:
    cs = doc["controllers"]
    head = "| | " + " | ".join(cs) + " |\n|---|" + "---|" * len(cs)
    title = doc.get("title", TITLE)
    command = doc.get("command", "python scripts/actuation_targets.py --docs")
    lines = [f"# {title}", "", f"Generated by `{command}`; do not edit.", ""]
    for c, extra in doc.get("variants", {}).items():
        lines.append(f"- `{c}`: ftaqc-lag with " + ", ".join(f"`{k.removeprefix(_L)}`" for k in extra))
    if doc.get("variants"):
        lines.append("")
    for preset, per in doc["chatter"].items():
        lines += [f"## Chatter on `{preset}` (60 s; actuation from 2 s on)", "", head]
        rows = (
            ("rotor total-variation rate [N/s]", "rotor_tv_rate_n_per_s", ".1f"),
            ("U1 std [m/s^2]", "u1_std", ".3f"),
            ("U1 variance above 5 Hz", "u1_hf_share", ".0%"),
            ("saturated rotor samples", "saturated_samples", ",d"),
            ("rotor commands outside [0, f_max]", "commands_outside_limits", ",d"),
        )
        for label, key, f in rows:
            lines.append(f"| {label} | " + " | ".join(_fmt(per[c].get("actuation", {}).get(key), f) for c in cs) + " |")
        lines.append("| transmissions | " + " | ".join(f"{per[c].get('transmissions', 0):,}" for c in cs) + " |")
        lines.append("| status | " + " | ".join(per[c]["status"] for c in cs) + " |")
        lines.append("")
    mc = doc["mc"]
    lines += [f"## Monte Carlo: {doc['mc_runs']} runs of 20 s on `mocap` (batch seed {doc['mc_seed']})", "",
              "Drawn: " + ", ".join(f"`{v}`" for v in doc["mc_vary"]) + " (the same draws for every controller).",
              "", head]  # fmt: skip
    lines.append("| ok (no violation) | " + " | ".join(f"{100 * mc[c]['ok'] / mc[c]['runs']:.1f} %" for c in cs) + " |")
    lines.append("| diverged | " + " | ".join(str(mc[c]["diverged"]) for c in cs) + " |")
    lines.append("| constraint violated | " + " | ".join(str(mc[c]["violated"]) for c in cs) + " |")
    lines.append("| runs with a saturated rotor | " + " | ".join(
        f"{100 * mc[c]['saturated_runs'] / mc[c]['runs']:.1f} %" for c in cs) + " |")  # fmt: skip
    tv = (_fmt(mc[c]["tv_rate_median"], ".1f") for c in cs)
    lines.append("| median rotor TV rate [N/s] | " + " | ".join(tv) + " |")
    lines += ["", "## Grids (20 s): status", "", head]

    def st(r: dict) -> str:
        if r["status"] == "ok":
            return "ok" if r["ok"] else "ok (raw breach)"
        t = r.get("status_time_s")
        return r["status"] + ("" if t is None else f" {t:.2f} s")

    for name, per in doc["grids"].items():
        lines.append(f"| {name} | " + " | ".join(st(per[c]) for c in cs) + " |")
    for name, per in doc["kept"].items():
        lines.append(f"| {name} (60 s) | " + " | ".join(st(per[c]) for c in cs) + " |")
    if doc.get("lag_latency"):
        lines += ["", f"## Lag x latency on `mocap` (20 s, noise seeds {', '.join(map(str, NOISE_SEEDS))}): ok / "
                  "violated / diverged", "", head]  # fmt: skip
        for name, per in doc["lag_latency"].items():
            cells = []
            for c in cs:
                rs = per[c]
                n_ok = sum(r["status"] == "ok" and r.get("ok", False) for r in rs)
                n_div = sum(r["status"] == "diverged" for r in rs)
                cells.append(f"{n_ok} / {len(rs) - n_ok - n_div} / {n_div}")
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
    paper = doc["chatter"]["paper"]
    lines += ["", "## The ideal plant's RMSVTE (`paper`, 60 s)", "", head]
    for a in AXES4:
        lines.append(f"| {a} | " + " | ".join(_fmt(paper[c].get("rmsvte", {}).get(a), ".4f") for c in cs) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("blfquad-out") / "actuation-targets")
    ap.add_argument("--runs", type=int, default=500)
    ap.add_argument("--controllers", default=",".join(CONTROLLERS))
    ap.add_argument("--mc-extra", action="append", default=[], help="another KEY=SPEC drawn in the Monte Carlo")
    ap.add_argument("--docs", action="store_true",
                    help="also write docs/actuation-targets.md (--ablation: -ablation.md, another --seed: -heldout.md)")
    ap.add_argument("--ablation", action="store_true", help="the columns of ftaqc-lag with each addition undone")
    ap.add_argument("--seed", type=int, default=21, help="the Monte Carlo's batch seed (21; held out: any other)")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    columns = list(ABLATION) if a.ablation else a.controllers.split(",")
    doc = collect(columns, a.runs, a.mc_extra, a.out, a.seed)
    if a.ablation:
        doc["title"] = "Ablation of ftaqc-lag's actuation redesign: each change undone alone (today's code)"
        doc["command"] = "python scripts/actuation_targets.py --ablation --docs"
    elif a.seed != 21:
        doc["title"] = f"Actuation on held-out draws (batch seed {a.seed}; the design was chosen on seeds 21 and 99)"
        doc["command"] = f"python scripts/actuation_targets.py --seed {a.seed} --controllers {a.controllers!r} --docs"
    doc["wall_time_s"] = round(time.perf_counter() - t0, 1)
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "targets.json").write_text(json.dumps(doc, indent=1, default=lambda v: None if math.isnan(v) else v))
    md = markdown(doc)
    (a.out / "targets.md").write_text(md)
    if a.docs:
        name = "actuation-heldout.md" if a.seed != 21 else "actuation-targets.md"
        name = "actuation-ablation.md" if a.ablation else name
        (ROOT / "docs" / name).write_text(md)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
