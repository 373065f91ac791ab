"""The figures of docs/flying-it.md, flown on today's code: the C twins in the loop against the numba engine.

For ftaqc and ftaqc-lag, on `paper`, `hardware-like`, `crazyflie` (60 s each) and RotorPy's crazyflie (`paper` with
:data:`ROTORPY_CRAZYFLIE`, 20 s at 1 kHz):
- float64 SIL against `blfquad run`'s flight (the engine; the Python loop with the compiled step on RotorPy): the
  largest relative difference of any logged output (rotor commands, U, u, Q(u), z, Phi, references, xi) and of
  the metrics;
- float32 SIL: status, violations (compensated, raw), the least margins, the largest relative difference of the
  metrics (MVTE and RMSVTE, six axes) from float64, and the quantizer's decisions that differ from float64's
  (samples x slots whose transmitted level differs), with the first such sample;
- the time of a 60-s `paper` flight: `blfquad run` against `blfquad sil` (the whole command, and the flight).

Usage: python scripts/sil_figures.py [--no-rotorpy] [--write]   (--write: replace the block in docs/flying-it.md)
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from blfquad.control import common as cm
from blfquad.control.quantizer import quantizer_levels
from blfquad.embedded.sil import simulate_sil
from blfquad.simulation import engine as en
from blfquad.simulation.runner import simulate

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "flying-it.md"
BEGIN, END = "<!-- sil-figures:begin -->", "<!-- sil-figures:end -->"
AXES = ("x", "y", "z", "phi", "theta", "psi")
# RotorPy's crazyflie set on RotorPy's Multirotor, assumed as flown (its 72 ms rotor lag), 20 s: RotorPy is slow
ROTORPY_CRAZYFLIE = ['plant.backend="rotorpy"', 'plant.rotorpy_vehicle="crazyflie"', "nominal.motor_tau_s=0.072",
                     "duration_s=20"]


def cases(rotorpy: bool) -> dict[str, tuple[str, list[str]]]:
    out = {"paper": ("paper", []), "hardware-like": ("hardware-like", []), "crazyflie (native)": ("crazyflie", [])}
    if rotorpy:
        out["RotorPy crazyflie (20 s)"] = ("paper", ROTORPY_CRAZYFLIE)
    return out


def rel_diff(a: np.ndarray, b: np.ndarray) -> float:
    """max |a - b| / max(|a|, |b|) over the finite entries (0 where both are 0; equal infinities count 0)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    same = (a == b) | (np.isnan(a) & np.isnan(b))
    scale = np.maximum(np.abs(a), np.abs(b))
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.where(same, 0.0, np.abs(a - b) / scale)
    return float(np.nanmax(r)) if r.size else 0.0


def metric_vector(res) -> np.ndarray:
    return np.array([res.metrics[a][k] for a in AXES for k in ("mvte", "rmsvte")])


def edge_gap(u: float, rho: float, u_min: float) -> float:
    """How near |u| is to an edge of eq. 4's bands (u_n, u_n/(1 + delta), u_n/(1 - delta)), relative to |u|."""
    delta = (1.0 - rho) / (1.0 + rho)
    lv = quantizer_levels(rho, u_min, 400)
    edges = np.concatenate([lv, lv / (1.0 + delta), lv / (1.0 - delta)])
    return float(np.min(np.abs(edges - abs(u))) / abs(u)) if u != 0.0 else 0.0


def decisions(a, b) -> dict:
    """The quantizer decisions of two logs compared: slots x samples whose transmitted level differs, all of them,
    and the first: its time, slot, the relative difference of the two inputs u there and how near the float64 u
    was to a band edge of eq. 4 (relative)."""
    n = min(len(a.log), len(b.log))
    o_q, o_u = en.L_OUT + cm.OUT_UQ, en.L_OUT + cm.OUT_URAW
    qa, qb = a.log[:n, o_q : o_q + 6], b.log[:n, o_q : o_q + 6]
    # the float32 levels are the float64 ones rounded (1e-7 relative); neighbouring levels are 5 % apart
    differ = np.abs(qa - qb) > 1e-4 * np.maximum(np.abs(qa), 1e-3)
    out = {"decisions_differ": int(differ.sum()), "decisions": int(differ.size), "first_differ_s": None}
    rows = np.flatnonzero(differ.any(axis=1))
    if rows.size:
        k = int(rows[0])
        slot = int(np.flatnonzero(differ[k])[0])
        ua, ub = float(a.log[k, o_u + slot]), float(b.log[k, o_u + slot])
        q = a.config["quantizer"]
        out.update(
            first_differ_s=float(a.log[k, en.L_T]), first_slot=slot, first_u_rel=abs(ua - ub) / abs(ua),
            first_edge_gap=edge_gap(ua, q["rho"], q["u_min"]),
        )
    return out


def summary(res) -> dict:
    c = res.constraints
    return {
        "status": res.status,
        "status_time_s": res.status_time_s,
        "violations": c["violations"],
        "violations_raw": c["violations_raw"],
        "min_margin": c["min_margin"],
        "min_margin_raw": c["min_margin_raw"],
        "wall_time_s": res.wall_time_s,
    }


def compare(controller: str, scenario: str, sets: list[str]) -> dict:
    ref = simulate(scenario, controller, sets=sets)
    s64 = simulate_sil(scenario, controller, "float64", sets)
    s32 = simulate_sil(scenario, controller, "float32", sets)
    n = min(len(ref.log), len(s64.log))
    out = slice(en.L_OUT, en.L_OUT + cm.OUT_SIZE)
    m64, m32 = metric_vector(s64), metric_vector(s32)
    with np.errstate(invalid="ignore", divide="ignore"):
        m_rel = np.abs(m32 - m64) / np.abs(m64)
    worst = int(np.nanargmax(m_rel))
    return {
        "engine": summary(ref),
        "float64": {
            **summary(s64),
            "samples": [len(ref.log), len(s64.log)],
            "outputs_max_rel": rel_diff(ref.log[:n, out], s64.log[:n, out]),
            "metrics_max_rel": rel_diff(metric_vector(ref), m64),
        },
        "float32": {
            **summary(s32),
            "metrics_max_rel": float(m_rel[worst]),
            "metrics_worst": f"{AXES[worst // 2]} {('MVTE', 'RMSVTE')[worst % 2]}",
            **decisions(s64, s32),
        },
    }


def cli_time(args: list[str]) -> tuple[float, float]:
    """(wall time of the whole command, its flight's wall time from result.json), best of two."""
    best = (np.inf, np.inf)
    for _ in range(2):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "blfquad", *args, "--out", tmp], check=True, capture_output=True)
            wall = time.perf_counter() - t0
            flight = json.loads((Path(tmp) / "result.json").read_text())["wall_time_s"]
        best = min(best, (wall, flight))
    return best


def fmt_status(s: dict) -> str:
    t = f" at {s['status_time_s']:.3f} s" if s["status_time_s"] is not None else ""
    return f"{s['status']}{t}"


def markdown(fig: dict) -> str:
    lines = [
        "| controller | case | float64: outputs, metrics (max rel. diff. from the engine) | float32: status, "
        "violations comp. / raw | float32 margins comp. / raw | float32 metrics (max rel. diff. from float64) | "
        "quantizer decisions differing (first) |",
        "|---|---|---|---|---|---|---|",
    ]
    for ctrl, per in fig["flights"].items():
        for case, r in per.items():
            a, b, e = r["float64"], r["float32"], r["engine"]
            f64 = f"{a['outputs_max_rel']:.1e}, {a['metrics_max_rel']:.1e}"
            if e["status"] != "ok":
                f64 += f" (engine: {fmt_status(e)})"
            first = "none"
            if b["first_differ_s"] is not None:
                first = (
                    f"{b['first_differ_s']:.3f} s, u_{b['first_slot'] + 1}: {b['first_u_rel']:.0e} apart, "
                    f"{b['first_edge_gap']:.0e} from a band edge"
                )
            lines.append(
                f"| {ctrl} | {case} | {f64} | {fmt_status(b)}, {b['violations']} / {b['violations_raw']} | "
                f"{b['min_margin']:.3f} / {b['min_margin_raw']:.3f} | {100 * b['metrics_max_rel']:.2f} % "
                f"({b['metrics_worst']}) | {b['decisions_differ']:,} of {b['decisions']:,} ({first}) |"
            )
    t = fig["timing"]
    lines += [
        "",
        "Time of a 60-s `paper` flight of ftaqc (best of two, the whole command / the flight alone): "
        f"`blfquad run` {t['run'][0]:.2f} s / {t['run'][1]:.2f} s, `blfquad sil --precision float64` "
        f"{t['sil'][0]:.2f} s / {t['sil'][1]:.2f} s: {t['sil'][0] / t['run'][0]:.2f}x the command, "
        f"{t['sil'][1] / t['run'][1]:.1f}x the flight.",
    ]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-rotorpy", action="store_true", help="skip RotorPy's crazyflie (slow)")
    ap.add_argument("--write", action="store_true", help="replace the generated block in docs/flying-it.md")
    args = ap.parse_args()
    fig: dict = {"flights": {}}
    for ctrl in ("ftaqc", "ftaqc-lag"):
        fig["flights"][ctrl] = {}
        for name, (scen, sets) in cases(not args.no_rotorpy).items():
            fig["flights"][ctrl][name] = compare(ctrl, scen, sets)
            print(ctrl, name, json.dumps(fig["flights"][ctrl][name]), flush=True)
    fig["timing"] = {
        "run": cli_time(["run", "paper", "--controller", "ftaqc"]),
        "sil": cli_time(["sil", "paper", "--controller", "ftaqc", "--precision", "float64"]),
    }
    md = markdown(fig)
    print(md)
    if args.write:
        text = DOC.read_text()
        head, rest = text.split(BEGIN, 1)
        _, tail = rest.split(END, 1)
        DOC.write_text(f"{head}{BEGIN}\n{md}\n{END}{tail}")
        print(f"wrote {DOC}")


if __name__ == "__main__":
    main()
