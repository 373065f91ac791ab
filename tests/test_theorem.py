"""Theorem 1 in numbers (analysis/theorem.py, ``blfquad theorem``, docs/theorem1.md): the constants against hand
computations from Table 2, T_r against eq. 58 and Lemma 1's envelope, V(t) against an independent recomputation
from the compiled engine's trajectory, and the command's refusals."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from blfquad.analysis import theorem as th
from blfquad.channels import AXES
from blfquad.simulation.runner import resolve, simulate

TABLE2 = {  # Table 2 of the paper, per channel x, y, z, phi, theta, psi
    "k1": [3.0, 3.0, 3.0, 2.0, 2.0, 1.5],
    "k2": [2.0, 2.0, 2.5, 2.0, 2.0, 1.5],
    "kd": [1.0] * 6,
    "delta": [0.1] * 6,
    "chi": [1400.0] * 6,
    "gamma": [6.0] * 6,
}


def test_the_paper_preset_flies_table2s_gains_and_c_and_y_equal_a_hand_computation():
    cfg, gains = resolve("paper", "ftaqc", [])
    for key, val in TABLE2.items():
        assert list(getattr(gains, key)) == val, key
    assert th.quantizer_u_min(cfg) == 0.1  # Table 2's u_min, on the channels
    # eq. 56 by hand: min{2 k1, 2 k2, gamma} = min{6, 4, 6}, min{6, 4, 6}, min{6, 5, 6}, min{4, 4, 6} x2, min{3, 3, 6}
    assert th.rate_c(gains.k1, gains.k2, gains.gamma).tolist() == [4.0, 4.0, 5.0, 4.0, 4.0, 3.0]
    # eq. 57 by hand at beta = 1/2 and W* = 0: lambda_1 lambda_3 = (1/2)(1/2)^(1/2) = 0.353553...,
    # Y = 0.1 + 0.1^2/4 + (k1 + k2 + 3) 0.353553: x, y: 0.1025 + 8 x 0.353553 = 2.930927; z: 8.5 x -> 3.107704;
    # phi, theta: 7 x -> 2.577374; psi: 6 x -> 2.223820
    y = th.offset_y(gains.delta, 0.1, gains.kd, gains.gamma, gains.k1, gains.k2, np.zeros(6), 0.5)
    assert y == pytest.approx([2.930927, 2.930927, 3.107704, 2.577374, 2.577374, 2.223820], abs=1e-6)
    # with a weight term: gamma W*^T W*/2 = 3 |W*|^2 adds on
    y2 = th.offset_y(gains.delta, 0.1, gains.kd, gains.gamma, gains.k1, gains.k2, np.full(6, 0.01), 0.5)
    assert y2 - y == pytest.approx(np.full(6, 0.03))
    # the rederived rate: min{sqrt 2 k1, sqrt 2 k2, 3 sqrt 2800}
    cr = th.rate_c_rederived(gains.k1, gains.k2, gains.gamma, gains.chi, 0.5)
    assert cr == pytest.approx(math.sqrt(2) * np.array([2.0, 2.0, 2.5, 2.0, 2.0, 1.5]))
    assert th.rate_c_linear(gains.k1, gains.k2, gains.gamma, gains.chi).tolist() == [4.0, 4.0, 5.0, 4.0, 4.0, 3.0]


def test_lemma3s_constant_as_printed_holds_only_from_beta_0382_and_the_sup_is_the_tight_one():
    x = np.logspace(-8, 3, 200_001)
    for beta in th.BETAS:
        gap = np.max(x**beta - x)
        assert gap <= th.lemma3_sup(beta) + 1e-12 and gap == pytest.approx(th.lemma3_sup(beta), rel=1e-6)
        holds = th.lemma3_constant(beta) >= gap
        assert holds == (beta >= (3 - math.sqrt(5)) / 2), beta
    assert th.lemma3_constant(0.5) == pytest.approx(0.5 * math.sqrt(0.5))


def test_t_r_is_eq58_at_a_point_and_the_time_lemma1s_envelope_takes_to_the_residual_level():
    v0, c, y, beta, gm = 1.0, 4.0, 0.5, 0.5, 0.5
    # eq. 58 by hand: [1 - (0.5/(0.5 x 4))^1] / (0.5 x 0.5 x 4) = 0.75 s
    assert th.settling_time(v0, c, y, beta, gm) == pytest.approx(0.75)
    assert th.residual_level(c, y, beta, gm) == pytest.approx(0.0625)
    # Lemma 1's proof: outside the set V-dot <= -Gamma c V^beta; integrate that envelope to the level
    v, t, h = v0, 0.0, 1e-5
    level = th.residual_level(c, y, beta, gm)
    while v > level:
        v -= h * gm * c * math.sqrt(v)
        t += h
    assert t == pytest.approx(0.75, abs=1e-4)
    assert th.settling_time(0.01, c, y, beta, gm) < 0  # already inside: no time needed
    # the residual level as a |z|/Phi bound: one barrier term at that bound equals the level
    for lev in (0.01, 0.5, 2.15):
        b = th.z_fraction_bound(lev)
        assert th.barrier_term(np.array([b * 0.3]), np.array([0.3]))[0] == pytest.approx(lev)


def test_the_comparison_system_and_the_inequality_check_on_known_signals():
    t = np.linspace(0.0, 2.0, 2001)
    v = th.comparison_solution(t, 1.0, 4.0, 0.5, 0.5)
    assert v[-1] == pytest.approx((0.5 / 4.0) ** 2, rel=1e-3)  # its equilibrium (Y/c)^(1/beta)
    # a V that follows the comparison system exactly satisfies eq. 55 (up to the trapezoid's O(h^2) error)
    rhs = -4.0 * np.sqrt(v) + 0.5
    doc = th.inequality_check(t, v, rhs, 3.0, np.zeros(len(t), dtype=bool), tol=2e-6)
    assert doc["holds_fraction"] == 1.0 and doc["fails"] == 0
    # a V that rises faster than the bound allows fails where it does, and the check says when
    bad = v.copy()
    bad[1000:] += np.linspace(0.0, 5.0, 1001)
    sw = np.zeros(len(t), dtype=bool)
    sw[1500] = True
    doc = th.inequality_check(t, bad, -4.0 * np.sqrt(bad) + 0.5, 1.5, sw)
    assert 0.45 < 1 - doc["holds_fraction"] < 0.55
    assert doc["first_fail_s"] == pytest.approx(1.0, abs=2e-3) and doc["fails_at_quantizer_switch"] == 2
    assert doc["fails_before_tc"] == pytest.approx(500, abs=2)


@pytest.fixture(scope="module")
def short_flight():
    cfg, gains = resolve("paper", "ftaqc", ["duration_s=3"])
    flight = th.fly_with_weights(cfg, gains)
    doc, series = th.analyse(cfg, gains, flight)
    return cfg, gains, flight, doc, series


def test_v_of_t_equals_an_independent_recomputation_from_the_engines_trajectory(short_flight):
    cfg, gains, flight, doc, series = short_flight
    res = simulate("paper", "ftaqc", sets=["duration_s=3"])  # the compiled engine
    assert np.array_equal(res.log, flight.result.log)  # the Python loop flew the same flight, bit for bit
    t = res.column("t")
    h = t[1] - t[0]
    centres = np.array(TABLE2_CENTRES)
    width = gains.rbf_width
    w_star = np.zeros((6, len(centres)))
    v = np.zeros((len(t), 6))
    ref = {
        "x": res.column("x_ref"), "y": res.column("y_ref"), "z": res.column("z_ref"),
        "phi": res.column("phi_d"), "theta": res.column("theta_d"), "psi": res.column("psi_ref"),
    }  # fmt: skip
    rate = dict(zip(AXES, ("vx", "vy", "vz", "phi_dot", "theta_dot", "psi_dot"), strict=True))
    for i, a in enumerate(AXES):
        z1, z2 = res.column(f"z1_{a}"), res.column(f"z2_{a}")
        p1, p2 = res.column(f"Phi1_{a}"), res.column(f"Phi2_{a}")
        # eq. 32 rebuilt from the trajectory: X_i = (e_{i,1}, x_{i,2}), eta from z_{i,2} and Phi_{i,2} (eq. 38)
        e1, x2 = res.column(a) - ref[a], res.column(rate[a])
        eta = z2 / (p2**2 - z2**2)
        phi = np.exp(-((e1[:, None] - centres) ** 2 + (x2[:, None] - centres) ** 2) / (2 * width**2))
        d = math.exp(-gains.chi[i] * gains.gamma[i] * h)
        w = np.zeros((len(t), len(centres)))
        for k in range(1, len(t)):
            w[k] = d * w[k - 1] + (1 - d) * eta[k - 1] * phi[k - 1] / gains.gamma[i]
        np.testing.assert_allclose(w, flight.w_hat[:, i], rtol=1e-9, atol=1e-15)
        w_star[i] = w[t >= t[-1] / 2].mean(axis=0)  # the late-mean proxy, by hand
        wt = w_star[i] - w
        v[:, i] = (
            0.5 * np.log(p1**2 / (p1**2 - z1**2))
            + 0.5 * np.log(p2**2 / (p2**2 - z2**2))
            + np.sum(wt * wt, axis=1) / (2 * gains.chi[i])
        )
    np.testing.assert_allclose(series["V"], v, rtol=1e-9, atol=1e-15)
    assert doc["V0"] == pytest.approx(dict(zip(AXES, v[0], strict=True)), rel=1e-9)
    assert doc["w_star"]["norm"] == pytest.approx(dict(zip(AXES, np.linalg.norm(w_star, axis=1), strict=True)))
    assert np.all(v > 0) and np.all(np.isfinite(v))


TABLE2_CENTRES = [-10.0, -6.0, -2.0, 0.0, 2.0, 6.0, 10.0]


def test_the_document_is_consistent_with_its_own_formulas(short_flight):
    cfg, gains, flight, doc, series = short_flight
    assert doc["beta"] == 0.5 and doc["Gamma"] == 0.5 and doc["status"] == "ok"
    for i, a in enumerate(AXES):
        lev = th.residual_level(doc["c"][a], doc["Y"][a], 0.5, 0.5)
        assert doc["residual_set"][a]["level"] == pytest.approx(lev)
        assert doc["residual_set"][a]["z_over_phi_bound"] == pytest.approx(math.sqrt(1 - math.exp(-2 * lev)))
        k = th.BETAS.index(0.5)
        assert doc["T_r"]["by_channel"][a][k][th.GAMMAS.index(0.5)] == pytest.approx(doc["T_r"]["at_beta_Gamma"][a])
        assert doc["T_r"]["at_beta_Gamma"][a] == pytest.approx(
            th.settling_time(doc["V0"][a], doc["c"][a], doc["Y"][a], 0.5, 0.5)
        )
        assert sum(doc["Y_terms"][a].values()) == pytest.approx(doc["Y"][a])
        assert 0.0 <= doc["inequality_holds_fraction"][a] <= 1.0
        z1 = np.abs(flight.result.column(f"z1_{a}") / flight.result.column(f"Phi1_{a}"))
        assert doc["residual_set"][a]["measured_max_z1_over_phi1"] == pytest.approx(float(z1.max()))
        assert series["level"][i] == pytest.approx(lev)
        ref = {"x": "x_ref", "y": "y_ref", "z": "z_ref", "phi": "phi_d", "theta": "theta_d", "psi": "psi_ref"}[a]
        e1 = np.abs((flight.result.column(a) - flight.result.column(ref)) / flight.result.column(f"Phi1_{a}"))
        assert doc["residual_set"][a]["measured_max_e1_over_phi1"] == pytest.approx(float(e1.max()))


def test_a_violated_barrier_makes_v_infinite_and_is_left_out_of_the_check():
    z = np.array([0.0, 0.5, 1.0, 2.0])
    b = th.barrier_term(z, np.ones(4))
    assert b[0] == 0.0 and b[1] == pytest.approx(0.5 * math.log(1 / 0.75)) and np.isinf(b[2]) and np.isinf(b[3])
    t = np.arange(4.0)
    doc = th.inequality_check(t, b, np.full(4, 10.0), 1.0, np.zeros(4, dtype=bool))
    assert doc["samples"] == 1 and doc["holds_fraction"] == 1.0


def run_cli(*args: str, cwd) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "blfquad", "theorem", *args], cwd=cwd, capture_output=True, text=True, timeout=300
    )


@pytest.mark.parametrize("controller", ["pid", "se3", "fls-pid", "ftaqc-lag", "nosuch"])
def test_the_command_refuses_a_controller_without_the_papers_lyapunov_structure(tmp_path, controller):
    proc = run_cli("paper", "--controller", controller, "--out", "out", cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"blfquad: error: --controller {controller}:"), proc.stderr
    assert "Traceback" not in proc.stderr and "ftaqc" in lines[0]
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(
    ("args", "names"),
    [
        (["--beta", "1"], "--beta"),
        (["--gamma", "0"], "--gamma"),
        (["--w-star", "mean"], "--w-star"),
        (["--set", "plant.mass=-1"], "plant.mass"),
    ],
)
def test_the_commands_other_bad_inputs_are_one_line_naming_the_field(tmp_path, args, names):
    proc = run_cli("paper", *args, "--out", "out", cwd=tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and names in lines[0], proc.stderr
    assert not (tmp_path / "out").exists()


def test_the_command_writes_theorem1_json_and_the_figure(tmp_path):
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "old.txt").write_text("kept")  # a non-empty --out: written into, as run does
    proc = run_cli("paper", "--out", "out", "--set", "duration_s=2", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((tmp_path / "out" / "theorem1.json").read_text())
    for key in ("c", "Y", "inequality_holds_fraction", "V0"):
        assert set(doc[key]) == set(AXES), key
    assert set(doc["T_r"]["by_channel"]) == set(AXES)
    assert len(doc["T_r"]["by_channel"]["x"]) == len(th.BETAS) and len(doc["T_r"]["by_channel"]["x"][0]) == 9
    assert set(AXES) <= set(doc["residual_set"]) and "z_over_phi_bound" in doc["residual_set"]["x"]
    assert (tmp_path / "out" / "theorem1.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (tmp_path / "out" / "old.txt").read_text() == "kept"
    assert "| c (eq. 56) | 4 | 4 | 5 | 4 | 4 | 3 |" in proc.stdout


NUMBER = re.compile(r"-?\d+(?:\.(\d+))?(?:e([-+]?\d+))?")


def same_up_to_last_digit(a: str, b: str) -> list[str]:
    """The differences between two renderings: the same words, each number within one unit of its last printed
    digit (another CPU can round a last bit differently; docs/evidence.md's rule)."""
    ta, tb = NUMBER.split(a), NUMBER.split(b)
    na, nb = list(NUMBER.finditer(a)), list(NUMBER.finditer(b))
    words_a = NUMBER.sub("#", a)
    words_b = NUMBER.sub("#", b)
    if words_a != words_b or len(na) != len(nb):
        return [f"the words differ (page {len(ta)} pieces, fresh {len(tb)})"]
    bad = []
    for x, y in zip(na, nb, strict=True):
        digits = len(x.group(1) or "")
        unit = 10.0 ** (int(x.group(2) or 0) - digits)
        if abs(float(x.group(0)) - float(y.group(0))) > 1.000001 * unit:
            bad.append(f"{x.group(0)} (page) vs {y.group(0)} (fresh)")
    return bad


def test_the_page_is_what_a_fresh_run_of_its_script_writes():
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "scripts"))
    import theorem_table as tt

    doc, _ = tt.flight()
    verbatim, _ = tt.flight("paper-verbatim")
    assert same_up_to_last_digit(tt.page_block(), tt.render(doc, verbatim)) == []
    # on paper-verbatim the check fails: the flight leaves a barrier, and eq. 55 does not hold everywhere before
    assert verbatim["barrier_left_at_s"] is not None and verbatim["analysed_until_s"] < verbatim["barrier_left_at_s"]
    assert min(verbatim["inequality_holds_fraction"].values()) < 0.95
    page = tt.PAGE.read_text()
    assert "\n## ftaqc-lag\n" in page and "](actuation.md)" in page and tt.FIGURE.is_file()
    assert "theorem1.md" in (tt.ROOT / "mkdocs.yml").read_text()
    # the comparison with the numbers themselves: the page's verdict holds on today's flight
    assert all(t < 0 for t in doc["T_r"]["at_beta_Gamma"].values())
    assert all(v == 1.0 for v in doc["inequality_holds_fraction"].values())
    for a in AXES:
        rs = doc["residual_set"][a]
        assert rs["z_over_phi_bound"] > 0.95 > 0.2 > rs["measured_max_z1_over_phi1"]


def test_the_comparison_of_renderings_catches_a_changed_number_and_a_changed_word():
    assert same_up_to_last_digit("a 0.9932 b 1.3e-05", "a 0.9933 b 1.4e-05") == []
    assert same_up_to_last_digit("a 0.9932", "a 0.9934") != []
    assert same_up_to_last_digit("holds 3", "fails 3") != []
