"""Claims of the paper's control building blocks (Section 3), checked against independent oracles.

RBF network (eqs. 14-15) and its adaptive law (eq. 32); the command filter (eq. 19); the attitude and thrust
extraction (eqs. 46-51); the smoothed actual control (eqs. 37-38, 41); where the quantizer sits in the loop;
and run-to-run determinism of the proposed controller.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

import blfquad
from blfquad.control import common as cm
from blfquad.control.command_filter import (
    FS_INIT,
    FS_SIZE,
    FS_XI,
    FS_XIDOT,
    filter_accel,
    filter_advance,
    filter_output,
    filter_params,
)
from blfquad.control.extraction import extract_attitude
from blfquad.control.ftaqc import smoothed_control
from blfquad.control.quantizer import quantizer_delta, quantizer_levels
from blfquad.control.rbf import rbf_adapt, rbf_basis, rbf_output
from blfquad.simulation.build import pack
from blfquad.simulation.runner import resolve

# Table 2
CENTRES = np.array([-10.0, -6.0, -2.0, 0.0, 2.0, 6.0, 10.0])
WIDTH = 3.0
CHI = 1400.0
GAMMA = 6.0


# ---- RBF network, eqs. 14-15 and 32 -----------------------------------------------------------------------
def direct_basis(x: np.ndarray) -> np.ndarray:
    """Eq. 15 typed from the paper: exp(-(X - A_j 1)^T (X - A_j 1) / (2 B^2)) for each node j."""
    out = np.empty(len(CENTRES))
    for j, a in enumerate(CENTRES):
        d = x - a * np.ones_like(x)
        out[j] = math.exp(-float(d @ d) / (2.0 * WIDTH**2))
    return out


def test_rbf_basis_equals_the_gaussian_of_eq15_for_random_inputs():
    rng = np.random.default_rng(1)
    phi = np.empty(len(CENTRES))
    for x in rng.uniform(-12.0, 12.0, size=(200, 2)):
        rbf_basis(x, CENTRES, WIDTH, phi)
        np.testing.assert_allclose(phi, direct_basis(x), rtol=1e-13, atol=1e-300)


def test_rbf_basis_peaks_at_one_on_a_centre_and_is_symmetric_about_it():
    phi = np.empty(len(CENTRES))
    rbf_basis(np.array([2.0, 2.0]), CENTRES, WIDTH, phi)
    assert phi[4] == 1.0  # X = A_5 (1, 1): distance 0
    assert np.argmax(phi) == 4
    np.testing.assert_allclose(phi[[3, 5]], np.exp(-np.array([8.0, 32.0]) / (2.0 * WIDTH**2)), rtol=1e-13)
    rbf_basis(np.array([0.0, 0.0]), CENTRES, WIDTH, phi)  # the centres are symmetric about 0, so is phi
    np.testing.assert_array_equal(phi, phi[::-1])


def test_rbf_output_is_the_dot_product_w_transpose_phi():
    rng = np.random.default_rng(2)
    for _ in range(50):
        w = rng.normal(size=7)
        phi = rng.uniform(0.0, 1.0, size=7)
        assert rbf_output(w, phi) == pytest.approx(float(w @ phi), rel=1e-13, abs=1e-15)


def eq32_exact(w0: np.ndarray, phi: np.ndarray, eta: float, chi: float, gamma: float, h: float) -> np.ndarray:
    """Closed-form solution of W' = chi eta phi - chi gamma W at t = h (eta, phi constant)."""
    w_inf = eta * phi / gamma
    return w_inf + (w0 - w_inf) * math.exp(-chi * gamma * h)


@pytest.mark.parametrize("h", [1e-5, 1e-4, 1e-3, 5e-3, 2e-2])
def test_rbf_adapt_is_the_exact_solution_of_eq32_over_one_step(h):
    rng = np.random.default_rng(3)
    w0 = rng.normal(size=7)
    x = rng.uniform(-3.0, 3.0, size=2)
    phi = np.empty(7)
    rbf_basis(x, CENTRES, WIDTH, phi)
    eta = 0.7
    w = w0.copy()
    rbf_adapt(w, phi, eta, CHI, GAMMA, h)
    np.testing.assert_allclose(w, eq32_exact(w0, phi, eta, CHI, GAMMA, h), rtol=1e-12, atol=1e-15)
    # an independent oracle: integrate eq. 32 itself with a stiff solver at tight tolerances
    sol = solve_ivp(
        lambda _t, y: CHI * eta * phi - CHI * GAMMA * y, (0.0, h), w0, method="Radau", rtol=1e-11, atol=1e-14
    )
    assert sol.success
    np.testing.assert_allclose(w, sol.y[:, -1], rtol=1e-7, atol=1e-11)


def test_rbf_adapt_stays_bounded_at_1ms_where_explicit_euler_of_eq32_blows_up():
    h = 1e-3
    assert abs(1.0 - CHI * GAMMA * h) > 1.0  # Euler's amplification factor at Table 2 values: |1 - 8.4| = 7.4
    assert h > 2.0 / (CHI * GAMMA)  # i.e. the step is above Euler's stability limit of about 0.24 ms
    phi = np.empty(7)
    rbf_basis(np.array([0.5, -0.3]), CENTRES, WIDTH, phi)
    eta = 2.0
    w_inf = eta * phi / GAMMA
    w = np.full(7, 1.0)
    w_euler = w.copy()
    bound = max(1.0, float(np.max(np.abs(w_inf))))
    for _ in range(50):
        rbf_adapt(w, phi, eta, CHI, GAMMA, h)
        w_euler = w_euler + h * (CHI * eta * phi - CHI * GAMMA * w_euler)
        assert np.all(np.abs(w) <= bound * (1.0 + 1e-12))  # a convex combination of W and eta phi / gamma
    np.testing.assert_allclose(w, w_inf, rtol=1e-12)  # and it settles on the equilibrium of eq. 32
    assert np.max(np.abs(w_euler)) > 1e30  # Euler: grows like 7.4^k


def test_rbf_adapt_with_zero_eta_only_decays_the_weights_at_rate_chi_gamma():
    w = np.linspace(-1.0, 1.0, 7)
    w0 = w.copy()
    rbf_adapt(w, np.ones(7), 0.0, CHI, GAMMA, 1e-4)
    np.testing.assert_allclose(w, w0 * math.exp(-CHI * GAMMA * 1e-4), rtol=1e-14)


# ---- command filter, eq. 19 -------------------------------------------------------------------------------
FILTER_CASES = [
    (1.0, 0.5, 1e-3),  # Table 2 verbatim
    (30.0, 0.5, 1e-3),  # paper preset
    (40.0, 0.8, 1e-3),  # attitude reference filter
    (20.0, 1.0, 5e-3),  # critically damped
    (5.0, 1.7, 1e-2),  # overdamped
]


def fresh_filter(xi: float, xi_dot: float) -> np.ndarray:
    fs = np.zeros(FS_SIZE)
    fs[FS_XI], fs[FS_XIDOT], fs[FS_INIT] = xi, xi_dot, 1.0
    return fs


@pytest.mark.parametrize(("wn", "p", "h"), FILTER_CASES)
def test_filter_params_equal_scipy_zoh_discretization_of_eq19(wn, p, h):
    a = np.array([[0.0, 1.0], [-(wn**2), -2.0 * p * wn]])
    b = np.array([[0.0], [wn**2]])
    ad, bd, *_ = scipy.signal.cont2discrete((a, b, np.eye(2), np.zeros((2, 1))), h, method="zoh")
    fp = filter_params(wn, p, h)
    np.testing.assert_allclose(fp[:4], ad.ravel(), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(fp[4:6], bd.ravel(), rtol=1e-12, atol=1e-15)
    rng = np.random.default_rng(4)
    for x0, x1, alpha in rng.normal(size=(20, 3)):
        fs = fresh_filter(x0, x1)
        filter_advance(alpha, fp, fs)
        expect = ad @ np.array([x0, x1]) + bd.ravel() * alpha
        np.testing.assert_allclose(fs[:2], expect, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize(("wn", "p", "h"), FILTER_CASES)
def test_filter_advance_matches_eq19_in_the_papers_tau_variables(wn, p, h):
    """Eq. 19 as printed: tau_1' = zeta tau_2, tau_2' = -2 p zeta tau_2 - zeta (tau_1 - alpha), xi = tau_1.

    In these variables xi' = zeta tau_2, so xi'' = -2 p zeta xi' - zeta^2 (xi - alpha): zeta is wn."""
    x0, x1, alpha = 0.3, -1.2, 0.9
    fs = fresh_filter(x0, x1)
    filter_advance(alpha, filter_params(wn, p, h), fs)

    def rhs(_t, tau):
        return [wn * tau[1], -2.0 * p * wn * tau[1] - wn * (tau[0] - alpha)]

    sol = solve_ivp(rhs, (0.0, h), [x0, x1 / wn], method="DOP853", rtol=1e-12, atol=1e-14)
    assert sol.success
    tau1, tau2 = sol.y[:, -1]
    assert fs[FS_XI] == pytest.approx(tau1, rel=1e-9, abs=1e-12)
    assert fs[FS_XIDOT] == pytest.approx(wn * tau2, rel=1e-9, abs=1e-11)


def second_order_step(t: np.ndarray, wn: float, p: float) -> tuple[np.ndarray, np.ndarray]:
    """Unit-step response (xi, xi_dot) of xi'' = -2 p wn xi' - wn^2 (xi - 1) from rest at 0 (0 < p < 1)."""
    wd = wn * math.sqrt(1.0 - p * p)
    env = np.exp(-p * wn * t)
    y = 1.0 - env * (np.cos(wd * t) + p / math.sqrt(1.0 - p * p) * np.sin(wd * t))
    yd = wn / math.sqrt(1.0 - p * p) * env * np.sin(wd * t)
    return y, yd


@pytest.mark.parametrize(("wn", "p"), [(30.0, 0.5), (1.0, 0.5), (40.0, 0.8)])
def test_command_filter_step_response_rises_overshoots_and_settles_on_alpha(wn, p):
    h = 1e-3
    fp = filter_params(wn, p, h)
    fs = np.zeros(FS_SIZE)
    n = int(round(12.0 / (p * wn) / h))  # twelve time constants of the envelope
    xi = np.empty(n + 1)
    xid = np.empty(n + 1)
    xi[0], xid[0] = filter_output(0.0, fp, fs)  # alpha(0) = 0, then a unit step
    for k in range(n):
        filter_advance(1.0, fp, fs)
        xi[k + 1], xid[k + 1] = filter_output(1.0, fp, fs)
    t = h * np.arange(n + 1)
    y, yd = second_order_step(t, wn, p)
    np.testing.assert_allclose(xi, y, atol=1e-10)  # the exact discretization is exact at the samples
    np.testing.assert_allclose(xid, yd, atol=1e-9 * wn)
    overshoot = math.exp(-math.pi * p / math.sqrt(1.0 - p * p))  # 16.3 % at p = 0.5
    assert xi.max() - 1.0 == pytest.approx(overshoot, abs=1e-4)
    t_peak = math.pi / (wn * math.sqrt(1.0 - p * p))
    assert t[np.argmax(xi)] == pytest.approx(t_peak, abs=h)
    assert abs(xi[-1] - 1.0) < 1e-5 and abs(xid[-1]) < 1e-4 * wn


def test_filter_output_starts_at_alpha0_with_zero_rate_as_the_paper_prescribes():
    """Eq. 19: tau_1(0) = alpha(0), tau_2(0) = 0; later calls do not re-initialize."""
    fp = filter_params(30.0, 0.5, 1e-3)
    fs = np.full(FS_SIZE, 123.0)
    fs[FS_INIT] = 0.0  # whatever is left in the slots, an uninitialized filter starts at alpha(0)
    assert filter_output(0.37, fp, fs) == (0.37, 0.0)
    assert filter_output(5.0, fp, fs) == (0.37, 0.0)  # same sample, new input: no reset
    filter_advance(0.37, fp, fs)  # alpha held at alpha(0): the filter is at equilibrium
    xi, xid = filter_output(0.37, fp, fs)
    assert xi == pytest.approx(0.37, abs=1e-15) and xid == pytest.approx(0.0, abs=1e-13)
    filter_advance(5.0, fp, fs)
    xi, xid = filter_output(0.37, fp, fs)
    assert xi > 0.37 and xid > 0.0  # it now follows its input instead of re-initializing


def test_filter_accel_is_the_continuous_law_and_the_derivative_of_the_filters_rate():
    rng = np.random.default_rng(5)
    for wn, p, _ in FILTER_CASES:
        fp = filter_params(wn, p, 1e-3)
        for x0, x1, alpha in rng.normal(size=(10, 3)):
            fs = fresh_filter(x0, x1)
            acc = filter_accel(alpha, fp, fs)
            assert acc == pytest.approx(-2.0 * p * wn * x1 - wn**2 * (x0 - alpha), rel=1e-14, abs=1e-12)
            # d/dt xi_dot over a tiny exact step
            eps = 1e-7
            fs2 = fresh_filter(x0, x1)
            filter_advance(alpha, filter_params(wn, p, eps), fs2)
            assert (fs2[FS_XIDOT] - x1) / eps == pytest.approx(acc, rel=1e-4, abs=1e-5 * wn**2)


# ---- extraction, eqs. 46-51 -------------------------------------------------------------------------------
def eqs46_48(phi: float, theta: float, psi: float, u_1: float) -> tuple[float, float, float]:
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st_ = math.cos(theta), math.sin(theta)
    cs, ss = math.cos(psi), math.sin(psi)
    return (cf * st_ * cs + sf * ss) * u_1, (cf * st_ * ss - sf * cs) * u_1, cf * ct * u_1


@settings(max_examples=300, deadline=None)
@given(
    phi=st.floats(-0.499, 0.499),
    theta=st.floats(-0.499, 0.499),
    psi=st.floats(-math.pi, math.pi),
    u_1=st.floats(0.05, 60.0),
)
def test_extraction_eqs49_51_inverts_eqs46_48(phi, theta, psi, u_1):
    u1, u2, u3 = eqs46_48(phi, theta, psi, u_1)
    phi_d, theta_d, thrust = extract_attitude(u1, u2, u3, psi, 0.0, 1.4)
    assert phi_d == pytest.approx(phi, abs=1e-12)
    assert theta_d == pytest.approx(theta, abs=1e-12)
    assert thrust == pytest.approx(u_1, rel=1e-12)


def test_extraction_floors_u3_before_eq51():
    # a negative u_3 (a transient of the z channel): floored, so the thrust stays positive
    phi_d, theta_d, thrust = extract_attitude(0.0, 0.0, -3.0, 0.2, 4.905, 0.6)
    assert (phi_d, theta_d, thrust) == (0.0, 0.0, 4.905)
    # with the floor the angles are those of eqs. 49-50 evaluated at u_3 = u3_min
    phi_d, theta_d, thrust = extract_attitude(1.0, 0.5, 2.0, 0.0, 4.905, 1.4)
    assert theta_d == pytest.approx(math.atan(1.0 / 4.905), rel=1e-14)
    assert phi_d == pytest.approx(math.atan(math.cos(theta_d) * (-0.5) / 4.905), rel=1e-14)
    assert thrust == pytest.approx(4.905 / (math.cos(phi_d) * math.cos(theta_d)), rel=1e-14)
    # an inactive floor changes nothing
    assert extract_attitude(1.0, 0.5, 9.0, 0.3, 4.905, 1.4) == extract_attitude(1.0, 0.5, 9.0, 0.3, 0.0, 1.4)


def test_extraction_clips_the_tilt_and_keeps_the_vertical_thrust_u3():
    tilt = 0.6
    phi_d, theta_d, thrust = extract_attitude(100.0, 0.0, 1.0, 0.0, 0.0, tilt)
    assert theta_d == tilt and phi_d == 0.0  # arctan(100) = 1.56 rad, clipped
    assert thrust * math.cos(phi_d) * math.cos(theta_d) == pytest.approx(1.0, rel=1e-14)
    phi_d, theta_d, thrust = extract_attitude(0.0, -100.0, 1.0, 0.0, 0.0, tilt)
    assert phi_d == tilt and theta_d == 0.0
    phi_d, theta_d, _ = extract_attitude(-100.0, 100.0, 1.0, 0.0, 0.0, tilt)
    assert theta_d == -tilt and phi_d == -tilt


# ---- the smoothed actual control, eqs. 37-38 and 41 -------------------------------------------------------
etas = st.floats(-1e6, 1e6, allow_nan=False)
deltas_small = st.floats(1e-3, 10.0)
big_deltas = st.floats(-1e4, 1e4, allow_nan=False)
kappas = st.floats(0.0, 0.5)


@settings(max_examples=500, deadline=None)
@given(eta=etas, delta=deltas_small, big=big_deltas, kappa=kappas)
def test_eq37_control_opposes_eta_so_eta_u_is_never_positive(eta, delta, big, kappa):
    u = smoothed_control(eta, delta, big, kappa)
    assert math.isfinite(u)
    assert eta * u <= 0.0
    assert abs(u) <= abs(big) / (1.0 - kappa) * (1.0 + 1e-12)  # never beyond the saturation level


@settings(max_examples=500, deadline=None)
@given(eta=etas, delta=deltas_small, big=big_deltas, kappa=kappas)
def test_eq41_one_minus_kappa_eta_u_is_below_delta_minus_eta_delta(eta, delta, big, kappa):
    u = smoothed_control(eta, delta, big, kappa)
    lhs = (1.0 - kappa) * eta * u
    ed = eta * big
    assert lhs == pytest.approx(-(ed * ed) / math.sqrt(ed * ed + delta * delta), rel=1e-12, abs=1e-300)
    assert lhs <= delta - ed + 1e-12 * (delta + abs(ed))


@pytest.mark.parametrize("sign", [1.0, -1.0])
@pytest.mark.parametrize("big", [0.3, -2.0, 50.0])
def test_eq37_saturates_to_minus_sign_eta_abs_delta_over_one_minus_kappa_for_large_eta_delta(sign, big):
    delta, kappa = 0.1, quantizer_delta(0.9)
    eta = sign * 1e7 / abs(big)  # |eta Delta| = 1e7 >> delta
    u = smoothed_control(eta, delta, big, kappa)
    assert u == pytest.approx(-sign * abs(big) / (1.0 - kappa), rel=1e-12)


@pytest.mark.parametrize("big", [0.3, -2.0, 50.0])
def test_eq37_is_linear_in_eta_near_zero_with_gain_delta_sq_over_one_minus_kappa_delta(big):
    delta, kappa = 0.1, quantizer_delta(0.9)
    gain = big * big / ((1.0 - kappa) * delta)
    for eta in (1e-9, -1e-9, 3e-10):
        assert smoothed_control(eta, delta, big, kappa) == pytest.approx(-gain * eta, rel=1e-10)
    assert smoothed_control(0.0, delta, big, kappa) == 0.0  # u = 0 whenever z_2 = 0 (notes: load-bearing)
    u1 = smoothed_control(1e-8, delta, big, kappa)
    assert smoothed_control(2e-8, delta, big, kappa) == pytest.approx(2.0 * u1, rel=1e-10)


# ---- where the quantizer sits -----------------------------------------------------------------------------
def on_quantizer_levels(values: np.ndarray, rho: float, u_min: float) -> np.ndarray:
    """True where a value is 0, +-u_n or +-u_n (1 + delta) (eq. 4), to 1e-12 relative."""
    lv = quantizer_levels(rho, u_min, 600)
    allowed = np.sort(np.concatenate([lv, lv * (1.0 + quantizer_delta(rho))]))
    a = np.abs(values)
    idx = np.clip(np.searchsorted(allowed, a), 1, len(allowed) - 1)
    nearest = np.minimum(np.abs(allowed[idx] - a), np.abs(allowed[idx - 1] - a))
    return (a == 0.0) | (nearest <= 1e-12 * a)


def columns(res, names: list[str]) -> np.ndarray:
    return np.column_stack([res.column(n) for n in names])


U_RAW = [f"u{i}" for i in range(1, 7)]
U_Q = [f"u{i}_q" for i in range(1, 7)]
U_CMD = ["U1", "U2", "U3", "U4"]


def test_quantizer_on_channels_puts_every_channel_input_on_eq4_levels():
    res = blfquad.simulate("paper", "ftaqc", sets=["duration_s=2"])
    assert res.status == "ok"
    uq, u = columns(res, U_Q), columns(res, U_RAW)
    assert on_quantizer_levels(uq, 0.9, 0.1).all()
    assert not on_quantizer_levels(u, 0.9, 0.1).all()  # the raw inputs are not: the check can fail
    assert np.mean(uq != u) > 0.5  # quantization is active, not a pass-through
    # the transmitted U_2..U_4 are the quantized attitude inputs u_4..u_6
    np.testing.assert_array_equal(columns(res, U_CMD[1:]), uq[:, 3:])
    assert res.transmissions > 0


def test_quantizer_on_commands_leaves_channel_inputs_unquantized_and_quantizes_U1_to_U4():
    res = blfquad.simulate("paper", "ftaqc", sets=["duration_s=2", 'quantizer.placement="commands"'])
    assert res.status == "ok"
    np.testing.assert_array_equal(columns(res, U_Q), columns(res, U_RAW))
    cmds = columns(res, U_CMD)
    assert on_quantizer_levels(cmds[:, 1:], 0.9, 0.1).all()
    cfg, gains = resolve("paper", "ftaqc", ["duration_s=2", 'quantizer.placement="commands"'])
    cp = pack(cfg, "ftaqc", gains).cp
    u1 = cmds[:, 0]
    unclamped = (u1 > cp[cm.H_U1MIN]) & (u1 < cp[cm.H_U1MAX])
    assert unclamped.mean() > 0.9
    assert on_quantizer_levels(u1[unclamped], 0.9, 0.1).all()  # the thrust too, where the clamp is idle
    assert not on_quantizer_levels(columns(res, U_RAW)[:, 3:], 0.9, 0.1).all()
    assert res.transmissions > 0


# ---- determinism ------------------------------------------------------------------------------------------
def test_ftaqc_flight_is_bit_identical_run_to_run():
    a = blfquad.simulate("paper", "ftaqc", sets=["duration_s=5"])
    b = blfquad.simulate("paper", "ftaqc", sets=["duration_s=5"])
    assert a.samples == 5000
    assert np.array_equal(a.log, b.log)
    assert np.array_equal(a.summary, b.summary)
    assert a.transmissions == b.transmissions
    assert a.metrics == b.metrics


def test_rbf_lattice_basis_equals_the_direct_gaussian_of_eq15():
    """The hot loop's one-exponential form of eq. 15 (Table 2's centres lie on a lattice of step 2)."""
    from blfquad.control.rbf import lattice, rbf_basis, rbf_basis_2d

    centres = np.array([-10.0, -6.0, -2.0, 0.0, 2.0, 6.0, 10.0])
    step, mult = lattice(centres)
    assert step == 2.0 and list(mult) == [-5, -3, -1, 0, 1, 3, 5]
    const = np.exp(-centres**2 / 9.0)
    rng = np.random.default_rng(3)
    fast, ref = np.empty(7), np.empty(7)
    for x0, x1 in [*rng.normal(0, 3, (300, 2)), (40.0, 40.0), (-80.0, 3.0), (1e6, -1e6)]:
        rbf_basis_2d(x0, x1, centres, 3.0, step, mult, const, fast)
        rbf_basis(np.array([x0, x1]), centres, 3.0, ref)
        np.testing.assert_allclose(fast, ref, rtol=1e-12, atol=1e-300)
    assert lattice([0.5, np.pi])[0] == 0.0  # no common step: the direct formula is used


def test_the_fused_rbf_block_is_the_basis_output_and_update_bit_for_bit():
    """The hot loop's RBF block (control/rbf.py rbf_fused, its lattice powers made once) against eqs. 15, 28 and
    32's three separate functions, for Table 2's lattice and a centre set without one."""
    from blfquad.control.rbf import MAX_POWER, POW_SIZE, lattice, rbf_adapt_decay, rbf_basis_2d, rbf_fused

    rng = np.random.default_rng(7)
    for centres in ([-10.0, -6.0, -2.0, 0.0, 2.0, 6.0, 10.0], [-16.0, -1.0, 0.0, 3.0, 16.0], [0.5, np.pi]):
        c = np.asarray(centres)
        n = c.size
        step, mult = lattice(c)
        mmax = int(np.max(np.abs(mult))) if mult.size else 0
        assert mmax <= MAX_POWER
        const = np.exp(-c * c / 9.0)
        # cp: centres, multiples, constants; cs: weights, then the powers' scratch
        cp = np.concatenate([c, mult if mult.size else np.zeros(n), const])
        w0 = rng.normal(0.0, 1.0, n)
        for x0, x1 in [*rng.normal(0, 3, (200, 2)), (15.0, 15.0), (-60.0, 1.0)]:
            eta = float(rng.normal())
            cs = np.concatenate([w0, np.zeros(POW_SIZE)])
            west = rbf_fused(cp, cs, n, x0, x1, 0, 3.0, step, n, 2 * n, 0, eta, 2.2e-4, 6.0, mmax, n)
            phi = np.empty(n)
            rbf_basis_2d(x0, x1, c, 3.0, step, mult if mult.size else np.zeros(n), const, phi)
            expect = 0.0
            for j in range(n):
                expect += w0[j] * phi[j]
            w = w0.copy()
            rbf_adapt_decay(w, phi, eta, 2.2e-4, 6.0)
            assert west.hex() == expect.hex()
            assert [v.hex() for v in cs[:n]] == [v.hex() for v in w]


@settings(max_examples=300, deadline=None)
@given(
    wn=st.floats(0.1, 3000.0),
    damping=st.floats(0.05, 5.0),
    h=st.floats(1e-5, 0.05),
)
def test_the_command_filters_discretization_agrees_with_scipys_expm(wn, damping, h):
    """control/command_filter.py takes the exponential in plain floats (the same bits on every machine, unlike
    scipy's, which multiplies through the CPU's OpenBLAS kernels); scipy.linalg.expm is the oracle. Compared in
    the balanced coordinates (xi, xi_dot / wn) the filter is computed in, to 1e-13 of the largest entry while
    wn h <= 2.5 (a filter a control step can carry), 1e-11 beyond (stiff: both lose digits there)."""
    import scipy.linalg

    from blfquad.control.command_filter import _filter_params

    a00, a01, a10, a11, b0, b1, _, _ = _filter_params.__wrapped__(wn, damping, h)
    m = np.array([[0.0, h, 0.0], [-wn * wn * h, -2.0 * damping * wn * h, wn * wn * h], [0.0, 0.0, 0.0]])
    ref = scipy.linalg.expm(m)
    ours = np.array([[a00, a01, b0], [a10, a11, b1]])
    scale = np.array([[1.0, 1.0 / wn, 1.0], [wn, 1.0, wn]])  # the balancing T = diag(1, wn)
    err = np.max(np.abs(ours - ref[:2]) / scale)
    assert err <= (1e-13 if wn * h <= 2.5 else 1e-11) * max(1.0, np.max(np.abs(ref[:2]) / scale))
