"""The explicit constants of ftaqc-lag's theorem on Omega_c (docs/actuation.md, "A theorem on an invariant set"),
evaluated for a preset: what the gains alone decide, before any unknown bound (W*, the RBF error, the mismatch,
the interconnection) is added.

For each column (a controller and its gains, a variant of them) it prints and writes:
- c_0, the decay rate of V (the smallest of 2 k_{i,1}, 2 k_{i,2}, gamma_i chi_i and the actuator step's
  k_3 - n_k / (2 theta_3 k_d) over the channels and inputs);
- the band where the barrier floor does not act, V <= c_floor = ln(1 / floor) / 2;
- C_expl, the part of the residual the gains fix: sum_i delta_i + sum_i u_min^2 / (4 theta_q k_{i,d}) (the
  smoothing residual of eq. 41 and the quantizer's u_min under the Young budget of the theorem);
- the invariance condition's necessary part, c_0 c_floor > C_expl: where it fails no level set in the band can
  be shown invariant, whatever the unknown terms (they only add to the residual);
- the smallest level the theorem could ever certify, c_min = C_expl / c_0, and its bound on the errors,
  |z| <= Phi sqrt(1 - exp(-2 c_min));
- the sampled-data check: eq. 37's slope K at the cap of delta_i reaches K h = 1 when |Delta| exceeds
  Phi_2 sqrt((1 - kappa) delta_max / h), per channel (below it, item 4's rule keeps K = omega_i).

Usage: python scripts/actuation_theorem.py [--preset paper] [--docs]   (--docs writes
docs/actuation-theorem-numbers.md; tests/test_actuation_theorem.py checks the page against a fresh run)
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PAGE = ROOT / "docs" / "actuation-theorem-numbers.md"
CHANNELS = ("x", "y", "z", "phi", "theta", "psi")
# The Young budget of the theorem: each channel's k_d eta^2 is split once, in equal shares, among the terms that
# need it (docs/actuation.md): on x, y, z the quantizer's u_min, the actuator error z_3 (the thrust along the
# body axis), the lag mismatch, the prediction error, the attitude error (the interconnection) and the RBF error;
# on roll, pitch, yaw the same less the prediction and the interconnection.
SHARES_POSITION = ("u_min", "z_3", "lag mismatch", "prediction", "interconnection", "RBF error")
SHARES_ATTITUDE = ("u_min", "z_3", "lag mismatch", "RBF error")
_L = "controller.ftaqc-lag."
COLUMNS: dict[str, tuple[str, list[str]]] = {
    "ftaqc-lag": ("ftaqc-lag", []),
    "ftaqc-lag, delta_max 0.1 on x, y": ("ftaqc-lag", [f"{_L}delta_max=[0.1,0.1,0.1,0.1,0.1,0.1]"]),
    "ftaqc (the paper's scheme)": ("ftaqc", []),
}


def shares(i: int, lag: bool) -> tuple[str, ...]:
    """The terms that share channel i's k_d eta^2 (the paper's scheme: the quantizer and the RBF error only)."""
    if not lag:
        return ("u_min", "RBF error") if i >= 3 else ("u_min", "interconnection", "RBF error")
    return SHARES_POSITION if i < 3 else SHARES_ATTITUDE


def constants(preset: str, controller: str, sets: list[str]) -> dict:
    """The theorem's explicit constants for one column (the module docstring)."""
    from blfquad.scenarios.schema import assumed_lag
    from blfquad.simulation.runner import resolve

    cfg, g = resolve(preset, controller, sets=sets)
    lag = controller == "ftaqc-lag"
    rho, u_min, h = cfg.quantizer.rho, cfg.quantizer.u_min, cfg.control_dt_s
    kappa = (1.0 - rho) / (1.0 + rho)
    floor = g.barrier_floor if lag else 1e-9
    sized = lag and any(w > 0.0 for w in g.rate_bandwidth)
    rows, rates, c_expl = [], [], 0.0
    for i, name in enumerate(CHANNELS):
        k1, k2, kd, gam, chi = g.k1[i], g.k2[i], g.kd[i], g.gamma[i], g.chi[i]
        # item 4: the residual of eq. 41 is the cap delta_max (the rule's delta_i <= delta_max); ftaqc: delta_i
        delta = g.delta_max[i] if sized and g.rate_bandwidth[i] > 0.0 else g.delta[i]
        theta_q = 1.0 / len(shares(i, lag))
        quant = u_min**2 / (4.0 * theta_q * kd)
        c_expl += delta + quant
        rates += [2.0 * k1, 2.0 * k2, gam * chi]
        phi2 = cfg.boundary2.mue * cfg.boundary2.scale[i] * (g.phi2_scale[i] if lag else 1.0)
        big_delta = phi2 * math.sqrt((1.0 - kappa) * delta / h)
        rows.append({
            "channel": name, "2 k_1": 2.0 * k1, "2 k_2": 2.0 * k2, "gamma chi": gam * chi, "delta": delta,
            "quantizer": quant, "omega h": (g.rate_bandwidth[i] * h) if sized else None,
            "relay |Delta|": big_delta, "Phi_2": phi2,
        })  # fmt: skip
    k3_rates = {}
    if lag and assumed_lag(cfg) > 0.0:
        theta3 = 1.0 / len(SHARES_POSITION)
        # the thrust's z_3 enters x, y, z along the body axis (three cross terms); each attitude input one
        k3_rates["U_1"] = g.k3 - 3.0 / (2.0 * theta3 * min(g.kd[:3]))
        theta3a = 1.0 / len(SHARES_ATTITUDE)
        for k, i in (("u_4", 3), ("u_5", 4), ("u_6", 5)):
            k3_rates[k] = g.k3 - 1.0 / (2.0 * theta3a * g.kd[i])
    c0 = min([*rates, *k3_rates.values()])
    c_floor = 0.5 * math.log(1.0 / floor)
    c_min = c_expl / c0 if c0 > 0.0 else math.inf
    return {
        "controller": controller, "sets": sets, "kappa": kappa, "h": h, "floor": floor, "rows": rows,
        "k3_rates": k3_rates, "c0": c0, "c_floor": c_floor, "C_expl": c_expl, "c_min": c_min,
        "holds": c0 * c_floor > c_expl, "z_bound_at_c_min": math.sqrt(1.0 - math.exp(-2.0 * c_min)),
    }  # fmt: skip


def markdown(preset: str, cols: dict[str, dict]) -> str:
    """The generated page."""
    out = [
        "# The theorem's explicit constants, evaluated (generated)",
        "",
        f"Generated by `python scripts/actuation_theorem.py --docs` for the `{preset}` preset; do not edit. The",
        "theorem and what each figure means: [Actuation](actuation.md#a-theorem-on-an-invariant-set-omega_c).",
        "",
        "## The invariance condition's necessary part",
        "",
        "| | " + " | ".join(cols) + " |",
        "|---|" + "---|" * len(cols),
    ]
    def row(label: str, f) -> str:
        return f"| {label} | " + " | ".join(f(c) for c in cols.values()) + " |"
    out += [
        row("decay rate c_0 [1/s]", lambda c: f"{c['c0']:.3g}"),
        row("floor inactive for V <= c_floor", lambda c: f"{c['c_floor']:.3f}"),
        row("c_0 c_floor [1/s]", lambda c: f"{c['c0'] * c['c_floor']:.3g}"),
        row("C_expl = sum delta_i + quantizer [1/s]", lambda c: f"{c['C_expl']:.3g}"),
        row("c_0 c_floor > C_expl", lambda c: "holds" if c["holds"] else "**fails**"),
        row("smallest certifiable level c_min = C_expl / c_0", lambda c: f"{c['c_min']:.3g}"),
        row("its bound |z| / Phi at c_min", lambda c: f"{c['z_bound_at_c_min']:.3f}"),
        "",
        "## Per channel",
        "",
    ]
    for label, c in cols.items():
        out += [f"### {label}", "", "| channel | 2 k_1 | 2 k_2 | gamma chi | delta_i (residual) "
                "| u_min^2 / (4 theta_q k_d) | omega_i h | K h >= 1 above abs(Delta) = | Phi_2 (final) |",
                "|---|---|---|---|---|---|---|---|---|"]
        for r in c["rows"]:
            wh = "-" if r["omega h"] is None else f"{r['omega h']:.3g}"
            out.append(f"| {r['channel']} | {r['2 k_1']:.3g} | {r['2 k_2']:.3g} | {r['gamma chi']:.4g} "
                       f"| {r['delta']:.3g} | {r['quantizer']:.3g} | {wh} | {r['relay |Delta|']:.3g} "
                       f"| {r['Phi_2']:.3g} |")
        if c["k3_rates"]:
            out += ["", "The actuator step's rate k_3 - n_k / (2 theta_3 k_d) [1/s]: "
                    + ", ".join(f"{k} {v:.3g}" for k, v in c["k3_rates"].items()) + "."]
        out.append("")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--preset", default="paper")
    ap.add_argument("--docs", action="store_true", help=f"write {PAGE.relative_to(ROOT)}")
    args = ap.parse_args(argv)
    cols = {label: constants(args.preset, ctrl, sets) for label, (ctrl, sets) in COLUMNS.items()}
    text = markdown(args.preset, cols)
    print(text)
    if args.docs:
        PAGE.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
