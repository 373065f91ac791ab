"""Every target of the ftaqc-lag issue, flown on today's code: prints and writes the figures the docs quote.

Cases (60-s flights of the `paper` preset unless said otherwise):
- rotor lag `plant.motor_tau_s` 0..60 ms in 5-ms steps, and mocap position latency 0..30 ms in 5-ms steps
  (the controllers assume the preset's nominal lag, 45 ms, and no delay);
- RotorPy's QDrone set (30 ms lag), beside Table 3's "Proposed" column; RotorPy's hummingbird and crazyflie
  (20 s at 1 kHz; RotorPy is slow);
- a reference period of 8 s, and a start 0.5 m off the reference on each axis, both signs;
- the ideal plant: ftaqc-lag against ftaqc (x, y, z RMSVTE) and pid (psi RMSVTE);
- ftaqc's strengths: disturbances x10 and a true mass of 0.8 and 1.8 kg (model 1.2 kg);
- speed: closed-loop steps per second of ftaqc-lag against ftaqc (best of 5 warm runs).
Each case is flown with ftaqc-lag and, for comparison, ftaqc. "ok" means status ok and zero violations of the raw
and the compensated errors.

Usage: python scripts/ftaqc_lag_targets.py [--out DIR] [--no-rotorpy]   (writes DIR/targets.json, targets.md)
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from blfquad.analysis.reproduce import PAPER_TABLE3
from blfquad.simulation.runner import simulate

AX = ("x", "y", "z", "psi")


def flight(controller: str, sets: list[str], scenario: str = "paper") -> dict:
    try:
        r = simulate(scenario, controller=controller, sets=sets, log=False)
    except Exception as exc:  # a refused start (initial barrier) is a result too
        return {"status": "refused", "detail": str(exc)}
    c = r.constraints
    return {
        "status": r.status,
        "status_time_s": r.status_time_s,
        "ok": r.status == "ok" and c["violations"] == 0 and c["violations_raw"] == 0,
        "violations": c["violations"],
        "violations_raw": c["violations_raw"],
        "min_margin": c["min_margin"],
        "min_margin_raw": c["min_margin_raw"],
        "metrics": {a: r.metrics[a] for a in AX},
        "wall_time_s": r.wall_time_s,
        "samples": r.samples,
    }


def cases(rotorpy: bool) -> dict[str, tuple[str, list[str]]]:
    out: dict[str, tuple[str, list[str]]] = {}
    for ms in range(0, 65, 5):
        out[f"lag {ms} ms"] = ("paper", [f"plant.motor_tau_s={ms / 1000}"])
    for ms in range(0, 35, 5):
        out[f"latency {ms} ms"] = ("paper", ['sensor.kind="mocap"', f"sensor.position_latency_s={ms / 1000}"])
    out["period 8 s"] = ("paper", ["reference.period_s=8"])
    for j, a in enumerate("xyz"):
        for sign in (1, -1):
            p0 = [0.0, 1.5, 2.0]
            p0[j] += 0.5 * sign
            out[f"start {a}{sign * 0.5:+.1f} m"] = ("paper", [f"initial.position={p0}"])
    out["disturbance x10"] = ("paper", ["disturbance.scale=10"])
    out["mass 0.8 kg"] = ("paper", ["plant.mass=0.8", "nominal.mass=1.2"])
    out["mass 1.8 kg"] = ("paper", ["plant.mass=1.8", "nominal.mass=1.2"])
    out["hardware-like"] = ("hardware-like", [])
    if rotorpy:
        out["RotorPy QDrone"] = ("paper", ['plant.backend="rotorpy"'])
        for v in ("hummingbird", "crazyflie"):
            veh = [f'plant.rotorpy_vehicle="{v}"', "duration_s=20"]
            out[f"RotorPy {v}"] = ("paper", ['plant.backend="rotorpy"', *veh])
    return out


def speed(controller: str, repeat: int = 5) -> float:
    best = min(simulate("paper", controller=controller, log=False).wall_time_s for _ in range(repeat))
    return 60000 / best


def markdown(doc: dict) -> str:
    lines = [
        "| case | ftaqc-lag | margin raw / comp. | RMSVTE x / y / z [m] | psi [rad] | ftaqc |",
        "|---|---|---|---|---|---|",
    ]
    for name, row in doc["cases"].items():
        lag, ft = row["ftaqc-lag"], row["ftaqc"]

        def st(f):
            if f["status"] == "refused":
                return "refused (initial barrier)"
            return f["status"] + ("" if f["status_time_s"] is None else f" at {f['status_time_s']:.3f} s")

        if lag["status"] == "refused":
            lines.append(f"| {name} | {st(lag)} | | | | {st(ft)} |")
            continue
        m = lag["metrics"]
        lines.append(
            f"| {name} | {st(lag)} | {lag['min_margin_raw']:.3f} / {lag['min_margin']:.3f} | "
            f"{m['x']['rmsvte']:.4f} / {m['y']['rmsvte']:.4f} / {m['z']['rmsvte']:.4f} | {m['psi']['rmsvte']:.4f} | "
            f"{st(ft)} |"
        )
    lines.append("")
    if "RotorPy QDrone" in doc["cases"]:
        m = doc["cases"]["RotorPy QDrone"]["ftaqc-lag"]["metrics"]
        lines += ["RotorPy QDrone beside Table 3 (Proposed), MVTE / RMSVTE:", "",
                  "| | " + " | ".join(AX) + " |", "|---|" + "---|" * len(AX),
                  "| ftaqc-lag, RotorPy QDrone | "
                  + " | ".join(f"{m[a]['mvte']:.4f} / {m[a]['rmsvte']:.4f}" for a in AX) + " |",
                  "| Table 3, Proposed | "
                  + " | ".join(f"{PAPER_TABLE3['ftaqc'][a]['mvte']:.4f} / {PAPER_TABLE3['ftaqc'][a]['rmsvte']:.4f}"
                               for a in AX) + " |", ""]
    i = doc["ideal"]
    lines += [
        "Ideal plant (`paper`, 60 s), RMSVTE: "
        + ", ".join(
            f"{a} {i['ftaqc-lag'][a]['rmsvte']:.4f} (ftaqc {i['ftaqc'][a]['rmsvte']:.4f}, "
            f"pid {i['pid'][a]['rmsvte']:.4f})"
            for a in AX
        )
        + ".",
        f"Speed: ftaqc-lag {doc['speed']['ftaqc-lag']:,.0f} steps/s, ftaqc {doc['speed']['ftaqc']:,.0f} steps/s "
        f"(ratio {doc['speed']['ratio']:.2f}; best of 5 warm 60-s runs, one core of "
        f"{doc.get('cpu', 'a 2-core Intel Xeon VM')}).",
        "",
    ]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("blfquad-out/ftaqc-lag-targets"))
    ap.add_argument("--no-rotorpy", action="store_true", help="skip the RotorPy flights (about 4 minutes)")
    args = ap.parse_args()
    t0 = time.perf_counter()
    doc: dict = {"cases": {}}
    for name, (scen, sets) in cases(not args.no_rotorpy).items():
        doc["cases"][name] = {c: flight(c, sets, scen) for c in ("ftaqc-lag", "ftaqc")}
        lag = doc["cases"][name]["ftaqc-lag"]
        ft = doc["cases"][name]["ftaqc"]["status"]
        print(f"{name:22s} ftaqc-lag {lag['status']:20s} ok={lag.get('ok')}  ftaqc {ft}", flush=True)
    doc["ideal"] = {c: flight(c, [])["metrics"] for c in ("ftaqc-lag", "ftaqc", "pid")}
    doc["speed"] = {c: speed(c) for c in ("ftaqc-lag", "ftaqc")}
    doc["speed"]["ratio"] = doc["speed"]["ftaqc-lag"] / doc["speed"]["ftaqc"]
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
    from _machine import cpu_model

    doc["cpu"] = f"a {os.cpu_count()}-core {cpu_model()}"
    doc["wall_time_s"] = time.perf_counter() - t0
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "targets.json").write_text(json.dumps(doc, indent=2) + "\n")
    (args.out / "targets.md").write_text(markdown(doc))
    print(markdown(doc))


if __name__ == "__main__":
    main()
