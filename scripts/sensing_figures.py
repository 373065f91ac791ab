"""The figures of docs/sensing.md (issue 22): what the flight stack's estimator (``sensor.estimator = "kalman"``,
preset `flight-stack`) gives the controllers against today's differenced mocap (``difference``, `hardware-like`),
on today's code. Prints them and writes DIR/sensing.json and DIR/sensing.md (``--docs``: also
docs/sensing-figures.md, which docs/sensing.md quotes).

* **closed loop**: every registered controller on `hardware-like` and on `flight-stack` (the same vehicle, motor lag
  and motion capture; flight-stack with ``sensor.estimator = "difference"`` is hardware-like bit for bit), 60 s:
  status, result.json's ``actuation`` (rotor total-variation rate, U1 std, saturated samples) and ``estimation``
  (RMS error of the state the controller was given);
* **the same flight**: the true trajectory of se3 on `flight-stack` (60 s) sensed by both estimators, sample for
  sample (the compiled sensor run over the logged truth), so the two estimates are of one flight;
* **latency and noise**: that replay with the mocap latency 0-40 ms and the position noise 0.25-2 mm;
* **ftaqc's start**: its barrier margins on the same vehicle with ideal sensing, differenced mocap and the flight
  stack, and the flight stack with the rate low-pass at other cutoffs (with se3's and pid's rotor variation).

Usage: python scripts/sensing_figures.py [--out DIR] [--docs] [--duration 60]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
POS, VEL, ATT, RATE = ("x", "y", "z"), ("vx", "vy", "vz"), ("phi", "theta", "psi"), ("phi_dot", "theta_dot", "psi_dot")
LATENCIES_MS = (0, 10, 20, 40)
NOISES_MM = (0.25, 0.5, 1.0, 2.0)


def rms3(est: dict[str, float], names: tuple[str, ...]) -> float:
    """The RMS over three axes of per-axis RMS errors: sqrt(mean of their squares)."""
    return float(np.sqrt(np.mean([est[n] ** 2 for n in names])))


def closed_loop(controllers: list[str], duration: float) -> dict:
    import blfquad

    out: dict = {}
    for preset in ("hardware-like", "flight-stack"):
        out[preset] = {}
        for c in controllers:
            r = blfquad.simulate(preset, controller=c, sets=[f"duration_s={duration}"], log=False)
            act, est = r.actuation, r.estimation
            out[preset][c] = {
                "status": r.status,
                "rotor_tv_rate_n_per_s": act["rotor_tv_rate_n_per_s"],
                "u1_std": act["u1_std"],
                "saturated_samples": act["saturated_samples"],
                "pos_rms_m": rms3(est, POS),
                "vel_rms_m_s": rms3(est, VEL),
                "att_rms_rad": rms3(est, ATT),
                "rate_rms_rad_s": rms3(est, RATE),
                "rmsvte_x": r.metrics["x"]["rmsvte"],
            }
    return out


def replay(truth: np.ndarray, preset: str, sets: list[str]) -> dict[str, float]:
    """The sensor of ``preset`` (with ``sets``) run over the true states ``truth`` (one row per control sample):
    the RMS estimation error over the samples."""
    from blfquad.plant import sensing as sn
    from blfquad.plant.params import P_SENS
    from blfquad.scenarios.loader import build_config
    from blfquad.simulation import build

    cfg = build_config(preset, sets)
    sp = build.plant_vector(cfg)[P_SENS : P_SENS + sn.SP_SIZE].copy()
    aux = build.initial_aux(cfg)
    h = cfg.control_dt_s
    sn.seed_sensor(sp)
    meas = np.empty(12)
    sse = np.zeros(12)
    for k in range(truth.shape[0]):
        sn.measure(k, k * h, h, truth[k], meas, sp, aux)
        sse += (meas - truth[k]) ** 2
    rms = np.sqrt(sse / truth.shape[0])
    return {"pos_rms_m": float(np.sqrt(np.mean(rms[0:3] ** 2))), "vel_rms_m_s": float(np.sqrt(np.mean(rms[6:9] ** 2)))}


def same_flight(duration: float) -> dict:
    import blfquad
    from blfquad.simulation import engine as en

    res = blfquad.simulate("flight-stack", controller="se3", sets=[f"duration_s={duration}"])
    truth = res.log[:, en.L_X : en.L_X + 12].copy()
    doc: dict = {"flight": f"se3 on flight-stack, {duration:g} s", "samples": int(truth.shape[0])}
    base = [f"duration_s={duration}"]
    doc["default"] = {est: replay(truth, "flight-stack", [*base, f'sensor.estimator="{est}"'])
                      for est in ("difference", "kalman")}  # fmt: skip
    doc["latency_ms"] = {
        str(ms): {est: replay(truth, "flight-stack", [*base, f'sensor.estimator="{est}"',
                                                       f"sensor.position_latency_s={ms / 1000}"])
                  for est in ("difference", "kalman")}
        for ms in LATENCIES_MS
    }  # fmt: skip
    doc["noise_mm"] = {
        str(mm): {est: replay(truth, "flight-stack", [*base, f'sensor.estimator="{est}"',
                                                       f"sensor.position_noise_m={mm / 1000}"])
                  for est in ("difference", "kalman")}
        for mm in NOISES_MM
    }  # fmt: skip
    return doc


CUTOFFS_HZ = (80, 150, 250, 450)


def ftaqc_start(duration: float) -> dict:
    import blfquad

    def one(preset: str, sets: list[str], c: str = "ftaqc") -> dict:
        r = blfquad.simulate(preset, controller=c, sets=[f"duration_s={duration}", *sets], log=False)
        k = r.constraints
        return {"status": r.status, "violations": k["violations"], "min_margin": k["min_margin"],
                "first_violation_time_s": k.get("first_violation_time_s"),
                "first_violation_channel": k.get("first_violation_channel"),
                "rotor_tv_rate_n_per_s": r.actuation["rotor_tv_rate_n_per_s"]}  # fmt: skip

    doc = {
        "hardware-like, ideal sensing": one("hardware-like", ['sensor.kind="ideal"']),
        "hardware-like": one("hardware-like", []),
        "flight-stack": one("flight-stack", []),
    }
    doc["cutoff_hz"] = {
        str(fc): {c: one("flight-stack", [f"sensor.gyro_cutoff_hz={fc}"], c) for c in ("ftaqc", "se3", "pid")}
        for fc in CUTOFFS_HZ
    }
    return doc


def targets(doc: dict) -> list[str]:
    """The issue's targets, each with its figure and whether it is met."""
    hw, fs = doc["closed_loop"]["hardware-like"], doc["closed_loop"]["flight-stack"]
    d = doc["same_flight"]["default"]
    lines = []
    ratio = d["kalman"]["vel_rms_m_s"] / d["difference"]["vel_rms_m_s"]
    lines.append(f"velocity RMS error, kalman / difference on the same flight: {ratio:.3f} (target <= 0.333): "
                 f"{'met' if ratio <= 1 / 3 else 'MISSED'}")  # fmt: skip
    pk, pd = d["kalman"]["pos_rms_m"], d["difference"]["pos_rms_m"]
    lines.append(f"position RMS error, kalman {pk * 1000:.3f} mm against the held sample's {pd * 1000:.3f} mm: "
                 f"{'met' if pk < pd else 'MISSED'}")  # fmt: skip
    bad = [c for c, v in fs.items() if v["status"] != "ok"]
    lines.append(f"every controller ok on flight-stack: {'met' if not bad else 'MISSED: ' + ', '.join(bad)}")
    for c in ("se3", "pid"):
        if c in fs:
            r = hw[c]["rotor_tv_rate_n_per_s"] / fs[c]["rotor_tv_rate_n_per_s"]
            lines.append(f"{c} rotor total variation, hardware-like / flight-stack: {r:.1f}x (target >= 3x): "
                         f"{'met' if r >= 3 else 'MISSED'}")  # fmt: skip
    return lines


def markdown(doc: dict) -> str:
    cl = doc["closed_loop"]
    lines = [
        "# Sensing figures",
        "",
        "Written by `scripts/sensing_figures.py` on today's code (do not edit by hand): the figures that",
        "[Sensing and estimation](sensing.md) quotes.",
        "",
        "## Targets",
        "",
        *[f"- {t}" for t in doc["targets"]],
        "",
        f"## Closed loop ({doc['duration_s']:g} s)",
        "",
        "Estimation errors are RMS over the samples, each the RMS of the three axes' (result.json `estimation`).",
        "",
        "| controller | preset | status | rotor TV [N/s] | U1 std [m/s^2] | saturated samples | position [mm] | "
        "velocity [mm/s] | attitude [mrad] | rates [mrad/s] |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for c in cl["hardware-like"]:
        for preset in ("hardware-like", "flight-stack"):
            v = cl[preset][c]
            lines.append(
                f"| {c} | `{preset}` | {v['status']} | {v['rotor_tv_rate_n_per_s']:.1f} | {v['u1_std']:.3f} | "
                f"{v['saturated_samples']} | {v['pos_rms_m'] * 1e3:.3f} | {v['vel_rms_m_s'] * 1e3:.2f} | "
                f"{v['att_rms_rad'] * 1e3:.3f} | {v['rate_rms_rad_s'] * 1e3:.2f} |"
            )
    sf = doc["same_flight"]
    lines += [
        "",
        f"## The same flight ({sf['flight']}, both sensors over its true states)",
        "",
        "| | difference | kalman |",
        "|---|---:|---:|",
        f"| position [mm] | {sf['default']['difference']['pos_rms_m'] * 1e3:.3f} | "
        f"{sf['default']['kalman']['pos_rms_m'] * 1e3:.3f} |",
        f"| velocity [mm/s] | {sf['default']['difference']['vel_rms_m_s'] * 1e3:.2f} | "
        f"{sf['default']['kalman']['vel_rms_m_s'] * 1e3:.2f} |",
        "",
        "### Against the mocap latency (position noise 0.5 mm)",
        "",
        "| latency [ms] | position, difference [mm] | position, kalman [mm] | velocity, difference [mm/s] | "
        "velocity, kalman [mm/s] |",
        "|---:|---:|---:|---:|---:|",
    ]
    for ms, v in sf["latency_ms"].items():
        lines.append(
            f"| {ms} | {v['difference']['pos_rms_m'] * 1e3:.3f} | {v['kalman']['pos_rms_m'] * 1e3:.3f} | "
            f"{v['difference']['vel_rms_m_s'] * 1e3:.2f} | {v['kalman']['vel_rms_m_s'] * 1e3:.2f} |"
        )
    lines += [
        "",
        "### Against the position noise (latency 10 ms)",
        "",
        "| noise [mm] | position, difference [mm] | position, kalman [mm] | velocity, difference [mm/s] | "
        "velocity, kalman [mm/s] |",
        "|---:|---:|---:|---:|---:|",
    ]
    for mm, v in sf["noise_mm"].items():
        lines.append(
            f"| {mm} | {v['difference']['pos_rms_m'] * 1e3:.3f} | {v['kalman']['pos_rms_m'] * 1e3:.3f} | "
            f"{v['difference']['vel_rms_m_s'] * 1e3:.2f} | {v['kalman']['vel_rms_m_s'] * 1e3:.2f} |"
        )
    fs = doc["ftaqc_start"]
    lines += [
        "",
        "## ftaqc's start",
        "",
        "| ftaqc on | status | violated samples | first violation | least margin (Phi - abs(z))/Phi |",
        "|---|---|---:|---|---:|",
    ]
    for name in ("hardware-like, ideal sensing", "hardware-like", "flight-stack"):
        v = fs[name]
        first = (f"{v['first_violation_channel']} at {v['first_violation_time_s']:.3f} s"
                 if v["first_violation_time_s"] is not None else "none")  # fmt: skip
        lines.append(f"| {name} | {v['status']} | {v['violations']} | {first} | {v['min_margin']:.4f} |")
    lines += [
        "",
        "### The flight stack's rate low-pass (`sensor.gyro_cutoff_hz`)",
        "",
        "| cutoff [Hz] | ftaqc | ftaqc violated samples | ftaqc least margin | se3 rotor TV [N/s] | "
        "pid rotor TV [N/s] |",
        "|---:|---|---:|---:|---:|---:|",
    ]
    for fc, v in fs["cutoff_hz"].items():
        f = v["ftaqc"]
        lines.append(
            f"| {fc} | {f['status']} | {f['violations']} | {f['min_margin']:.4f} | "
            f"{v['se3']['rotor_tv_rate_n_per_s']:.1f} | {v['pid']['rotor_tv_rate_n_per_s']:.1f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    from blfquad.control.registry import SPECS

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "blfquad-out" / "sensing")
    ap.add_argument("--docs", action="store_true", help="also write docs/sensing-figures.md")
    ap.add_argument("--duration", type=float, default=60.0)
    args = ap.parse_args(argv)
    doc: dict = {"duration_s": args.duration}
    doc["closed_loop"] = closed_loop(list(SPECS), args.duration)
    doc["same_flight"] = same_flight(args.duration)
    doc["ftaqc_start"] = ftaqc_start(args.duration)
    doc["targets"] = targets(doc)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "sensing.json").write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    text = markdown(doc)
    (args.out / "sensing.md").write_text(text, encoding="utf-8")
    if args.docs:
        (ROOT / "docs" / "sensing-figures.md").write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
