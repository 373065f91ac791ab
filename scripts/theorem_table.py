"""The tables of docs/theorem1.md ("What Theorem 1 guarantees"), from a fresh flight of the `paper` preset with
ftaqc (analysis/theorem.py), and its figure docs/img/theorem1-paper.png.

Usage: python scripts/theorem_table.py            print the generated block
       python scripts/theorem_table.py --write    write it into docs/theorem1.md (between the markers) and the figure
tests/test_theorem.py flies it again and checks the page against a fresh run.
"""

from __future__ import annotations

import sys
from pathlib import Path

from blfquad.analysis import theorem as th
from blfquad.channels import AXES
from blfquad.simulation.runner import resolve

ROOT = Path(__file__).resolve().parent.parent
PAGE = ROOT / "docs" / "theorem1.md"
FIGURE = ROOT / "docs" / "img" / "theorem1-paper.png"
START = "<!-- theorem-table:start (scripts/theorem_table.py --write; do not edit) -->"
END = "<!-- theorem-table:end -->"


def flight(preset: str = "paper") -> tuple[dict, dict]:
    """theorem1.json's document and the figure's series for ``preset`` at beta = Gamma = 1/2, W* late-mean."""
    cfg, gains = resolve(preset, "ftaqc", [])
    fl = th.fly_with_weights(cfg, gains)
    return th.analyse(cfg, gains, fl)


def _f(v: float | None, fmt: str) -> str:
    return "-" if v is None else format(v, fmt)


def render(doc: dict, verbatim: dict | None = None) -> str:
    """The generated block of the page from one theorem1.json document (and ``paper-verbatim``'s, where eq. 55
    fails)."""
    rs, lin = doc["residual_set"], doc["linear_form"]
    lines = [START, "", "### The numbers for `paper` (beta = Gamma = 1/2, W* = the late-flight mean of W^)", ""]
    lines += th.markdown_table(doc)
    bound_min = min(rs[a]["z_over_phi_bound"] for a in AXES)
    meas_max = max(rs[a]["measured_max_z1_over_phi1"] for a in AXES)
    vmax = max(rs[a]["V_max"] / rs[a]["level"] for a in AXES)
    lam = doc["lambda1_lambda3"]
    x = lin["check"]["x"]
    lines += [
        "",
        f"In words: the residual set allows |z_(i,1)| up to {bound_min:.3f} Phi_(i,1) or more on every channel; the "
        f"flight's largest |z_(i,1)|/Phi_(i,1) is {meas_max:.3f}. The largest V_i(t) of the flight is "
        f"{100 * vmax:.1f} % of its channel's residual level, and V_i(0) is already inside the set, so eq. 58 "
        "gives a negative T_r on every channel.",
        "",
        f"Of Y, the Lemma 3 term (k_(i,1) + k_(i,2) + gamma_i/2) lambda_1 lambda_3 is "
        f"{min(doc['Y_terms'][a]['lemma3'] / doc['Y'][a] for a in AXES):.1%} or more on every channel;"
        f" lambda_1 lambda_3 = {lam['printed']:.4f} as printed (the tight constant of Lemma 3 is {lam['sup']:.4f}).",
        "",
        f"Eq. 45 before Lemma 3 (`V-dot <= -c V + Y` with `Y = delta_i + u_min^2/(4 k_(i,d)) + gamma_i W*^T W*/2`) "
        f"fails on x on {x['fails']} samples, all before T_c = {doc['tc_s']:g} s (from {_f(x['first_fail_s'], '.3f')} "
        f"to {_f(x['last_fail_s'], '.3f')} s; {x['fails_at_quantizer_switch']} of them at a quantizer switch), by "
        f"at most {_f(x['worst_excess'], '.3f')} 1/s at t = {_f(x['worst_at_s'], '.3f')} s; on the other channels it "
        f"holds on {min(lin['holds_fraction'][a] for a in AXES[1:]):.4f} of the samples or more.",
        "",
        "### The bound the proof holds before Lemma 3 (eq. 45, corrected)",
        "",
        "`V-dot <= -c V + Y` with `c = min{2 k_(i,1), 2 k_(i,2), chi_i gamma_i}` and "
        "`Y = delta_i + u_min^2/(4 k_(i,d)) + gamma_i W*^T W*/2` gives `V(t) <= V(0) e^(-c t) + (Y/c)(1 - e^(-c t))`:"
        " exponential, to the level Y/c.",
        "",
        "| | " + " | ".join(AXES) + " |",
        "|---|" + "---|" * len(AXES),
        "| c | " + " | ".join(f"{lin['c'][a]:.3g}" for a in AXES) + " |",
        "| Y | " + " | ".join(f"{lin['Y'][a]:.4f}" for a in AXES) + " |",
        "| level max(V(0), Y/c) | " + " | ".join(f"{linear_level(doc, a):.4f}" for a in AXES) + " |",
        "| bound on abs(z1)/Phi1 from it | "
        + " | ".join(f"{th.z_fraction_bound(linear_level(doc, a)):.4f}" for a in AXES)
        + " |",
        "| flown max abs(z1)/Phi1 | " + " | ".join(f"{rs[a]['measured_max_z1_over_phi1']:.4f}" for a in AXES) + " |",
        "| flown max V(t) | " + " | ".join(f"{rs[a]['V_max']:.4f}" for a in AXES) + " |",
        "| V(t) stays below the level | "
        + " | ".join("yes" if rs[a]["V_max"] <= linear_level(doc, a) else "no" for a in AXES)
        + " |",
        "",
        "### How the conclusions move with the W* proxy",
        "",
        "| W* proxy | max abs(W*) over channels | Y, x ... psi | bound on abs(z1)/Phi1, smallest | T_r, largest [s] |"
        " eq. 55 holds, smallest |",
        "|---|---|---|---|---|---|",
    ]
    for px, per in doc["w_star_sensitivity"].items():
        ys = " / ".join(f"{per[a]['Y']:.3f}" for a in AXES)
        lines.append(
            f"| {px}: {th.WSTAR_MEANING[px]} | {max(per[a]['w_star_norm'] for a in AXES):.2e} | {ys} | "
            f"{min(per[a]['z_over_phi_bound'] for a in AXES):.4f} | {max(per[a]['T_r'] for a in AXES):.3f} | "
            f"{min(per[a]['holds_fraction'] for a in AXES):.4f} |"
        )
    grid = doc["T_r"]
    lines += [
        "",
        "### beta and Gamma over (0, 1): the x channel",
        "",
        "Each cell: the bound on abs(z_(1,1))/Phi_(1,1) from the residual set, then T_r (eq. 58) in seconds. "
        "The last column says whether eq. 52 holds with the printed lambda_1 lambda_3 = (1 - beta) beta^(1 - beta).",
        "",
        "| beta \\ Gamma | " + " | ".join(f"{g:g}" for g in grid["Gamma"]) + " | eq. 52 as printed |",
        "|---|" + "---|" * (len(grid["Gamma"]) + 1),
    ]
    bg = doc["residual_set"]["bound_grid"]["by_channel"]["x"]
    for r, b in enumerate(grid["beta"]):
        cells = [f"{_bound(bg[r][col])} ({grid['by_channel']['x'][r][col]:.2f})" for col in range(len(grid["Gamma"]))]
        holds = lam["by_beta"][str(b)]["eq52_holds"]
        lines.append(f"| {b:g} | " + " | ".join(cells) + f" | {'holds' if holds else 'fails'} |")
    pos, pos_bad, pos_valid = positive_points(doc)
    total = sum(len(row) for a in AXES for row in grid["by_channel"][a])
    lines += [
        "",
        f"T_r > 0 at {pos} of the {total} (channel, beta, Gamma) points, {pos_bad} of them at a beta where eq. 52 "
        f"as printed fails; with Lemma 3's tight constant in Y instead (valid at every beta), T_r > 0 at "
        f"{pos_valid} of them.",
    ]
    lo, ratio = smallest_valid_bound(doc)
    lines += [
        "",
        f"Where eq. 52 holds (beta >= 0.4 on the grid), the smallest bound on abs(z_(i,1))/Phi_(i,1) over the grid "
        f"and the channels is {lo:.4f}; on every channel its smallest one is at least {ratio:.1f} times the flight's "
        "largest abs(z_(i,1))/Phi_(i,1).",
        "",
    ]
    cr = doc["c_rederived"]
    b_re = [th.z_fraction_bound(th.residual_level(cr[a], doc["Y"][a], doc["beta"], doc["Gamma"])) for a in AXES]
    lines += [
        f"With the rederived rate c (2^beta k in place of 2k) the bound on abs(z_(i,1))/Phi_(i,1) at beta = Gamma = "
        f"1/2 is {min(b_re):.4f} or more on every channel.",
    ]
    if verbatim is not None:
        frac = verbatim["inequality_holds_fraction"]
        fails = [a for a in AXES if frac[a] < 1.0]
        worst = {a: verbatim["inequality"][a] for a in fails}
        lines += [
            "",
            "### The check can fail: `paper-verbatim`",
            "",
            f"`paper-verbatim` (Table 2 verbatim, [Derivation](derivation.md)): the raw state error leaves its "
            f"barrier at t = {verbatim['raw_error_left_at_s']:.3f} s, the compensated z of eq. 20 (which V is made "
            f"of) at t = {verbatim['barrier_left_at_s']:.3f} s; up to there eq. 55 holds on "
            + ", ".join(f"{a} {frac[a]:.4f}" for a in AXES)
            + " of the samples"
            + (
                "; where it fails the largest excess is "
                + ", ".join(f"{a} {worst[a]['worst_excess']:.3g} 1/s at {worst[a]['worst_at_s']:.3f} s" for a in fails)
                if fails
                else ""
            )
            + ".",
        ]
    ft = doc["finite_time_comparison"]
    lines += [
        "",
        "### One error, two laws",
        "",
        f"z_(1,1) from its largest value in the flight, z0 = {ft['z0']:.4f} m, with k = k_(1,1) = {ft['k']:g} 1/s:",
        "",
        "| law | time |",
        "|---|---|",
        f"| z-dot = -k z (exponential) | {ft['exponential_time_to_eps_s']:.3f} s to {ft['eps']:g} z0, never 0 |",
        f"| z-dot = -k abs(z)^{ft['alpha']:g} sgn z (finite time) | exactly 0 at "
        f"{ft['finite_time_settling_s']:.3f} s |",
        "",
        END,
    ]
    return "\n".join(lines)


def linear_level(doc: dict, a: str) -> float:
    """The level eq. 45's comparison system keeps V below from V(0): max(V(0), Y/c)."""
    lin = doc["linear_form"]
    return max(doc["V0"][a], lin["Y"][a] / lin["c"][a])


def smallest_valid_bound(doc: dict) -> tuple[float, float]:
    """(the smallest |z1|/Phi1 bound of the grid at the betas where eq. 52 as printed holds, over the channels; the
    smallest ratio of a channel's smallest such bound to its flown largest |z1|/Phi1)."""
    lam, grid = doc["lambda1_lambda3"]["by_beta"], doc["residual_set"]["bound_grid"]
    rows = [r for r, b in enumerate(grid["beta"]) if lam[str(b)]["eq52_holds"]]
    per = {a: min(min(grid["by_channel"][a][r]) for r in rows) for a in AXES}
    rs = doc["residual_set"]
    return min(per.values()), min(per[a] / rs[a]["measured_max_z1_over_phi1"] for a in AXES)


def positive_points(doc: dict) -> tuple[int, int, int]:
    """(points of the beta x Gamma grid with T_r > 0, those at a beta where eq. 52 as printed fails, those that stay
    positive with Lemma 3's tight constant (1 - beta) beta^(beta/(1 - beta)) in Y)."""
    grid, lam = doc["T_r"], doc["lambda1_lambda3"]["by_beta"]
    pos = bad = valid = 0
    for a in AXES:
        for r, b in enumerate(grid["beta"]):
            for col, g in enumerate(grid["Gamma"]):
                if grid["by_channel"][a][r][col] <= 0:
                    continue
                pos += 1
                bad += not lam[str(b)]["eq52_holds"]
                y_printed = doc["Y"][a] - doc["Y_terms"][a]["lemma3"]  # the terms that do not depend on beta
                share = doc["Y_terms"][a]["lemma3"] / th.lemma3_constant(doc["beta"])  # k1 + k2 + gamma/2
                y_tight = y_printed + share * max(th.lemma3_sup(b), th.lemma3_constant(b))
                valid += th.settling_time(doc["V0"][a], doc["c"][a], y_tight, b, g) > 0
    return pos, bad, valid


def _bound(v: float) -> str:
    return f"{v:.4f}" if v >= 1e-4 else f"{v:.1e}"


def write_page(block: str) -> None:
    text = PAGE.read_text()
    a, b = text.index(START), text.index(END) + len(END)
    PAGE.write_text(text[:a] + block + text[b:])


def page_block() -> str:
    text = PAGE.read_text()
    return text[text.index(START) : text.index(END) + len(END)]


def main() -> None:
    doc, series = flight()
    block = render(doc, flight("paper-verbatim")[0])
    if "--write" in sys.argv[1:]:
        write_page(block)
        th.figure(series, doc, FIGURE)
        print(f"wrote {PAGE} and {FIGURE}")
    else:
        print(block)


if __name__ == "__main__":
    main()
