"""Tests of the barrier boundary Phi(t) (paper eqs. 7-9, Remarks 1 and 3)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.interpolate import BPoly

from blfquad.control import boundary as bd
from blfquad.control.boundary import (
    BP_SIZE,
    BS_M,
    BS_MU0,
    BS_MUE,
    BS_NREFUSED,
    BS_SIZE,
    boundary_eval,
    boundary_floor,
    boundary_init,
    boundary_params,
    boundary_step,
    branch_eval,
    dip_bound,
    transition_coeffs,
    transition_min_bound,
)

DT = 1e-3


def printed_branch(t: float, mu0: float, mue: float, Tc: float) -> float:
    """Eq. 7 branch, typed straight from the paper."""
    if t >= Tc:
        return mue
    return (mu0 - t / Tc) * math.exp(1.0 - Tc / (Tc - t)) + mue


def drive(bp: np.ndarray, ts: np.ndarray, zs: np.ndarray) -> dict:
    """Run boundary_step over the grid; record values, counters and the states around each trigger."""
    bs = boundary_init(bp)
    n = len(ts)
    phi = np.empty(n)
    phid = np.empty(n)
    phidd = np.empty(n)
    m = np.empty(n)
    triggers = []
    for i in range(n):
        before = bs.copy()
        _, _, phidd[i] = boundary_eval(ts[i], bp, bs)
        phi[i], phid[i] = boundary_step(ts[i], zs[i], bp, bs)
        m[i] = bs[BS_M]
        if bs[BS_M] != before[BS_M]:
            triggers.append((i, before, bs.copy()))
    return {"phi": phi, "phid": phid, "phidd": phidd, "m": m, "triggers": triggers, "state": bs}


# ------------------------------------------------------------------------------------------------ layout


def test_parameter_vector_packs_the_named_slots():
    bp = boundary_params(kind="exponential", Tc=2.0, mu0=0.9, mue=0.4, alpha=3.0, exp_final=0.2, scale=2.5)
    assert bp.shape == (BP_SIZE,) and bp.dtype == np.float64
    assert bp[bd.BP_KIND] == 1.0 and bp[bd.BP_TC] == 2.0 and bp[bd.BP_MU0] == 0.9 and bp[bd.BP_MUE] == 0.4
    assert bp[bd.BP_ALPHA] == 3.0 and bp[bd.BP_EXPFINAL] == 0.2 and bp[bd.BP_SCALE] == 2.5
    d = boundary_params()
    assert (d[bd.BP_DT], d[bd.BP_A], d[bd.BP_MUSTAR], d[bd.BP_L], d[bd.BP_ADAPT]) == (0.3, 2.0, 0.1, 1.1, 1.0)
    assert boundary_init(d).shape == (BS_SIZE,)
    with pytest.raises(ValueError):
        boundary_params(kind="linear")


# ------------------------------------------------------------------------------------------------ eq. 7


def test_adjustable_branch_equals_printed_formula_and_reaches_mue_at_Tc():
    bp = boundary_params()
    bs = boundary_init(bp)
    assert boundary_eval(0.0, bp, bs)[0] == pytest.approx(0.8 + 0.7, abs=1e-15)
    for t in [0.0, 0.1, 0.77, 1.5, 2.2, 2.9, 2.999]:
        assert boundary_eval(t, bp, bs)[0] == pytest.approx(printed_branch(t, 0.8, 0.7, 3.0), rel=1e-14)
    assert abs(boundary_eval(3.0 - 1e-3, bp, bs)[0] - 0.7) < 1e-12
    for t in [3.0, 3.5, 100.0]:
        assert boundary_eval(t, bp, bs) == (0.7, 0.0, 0.0)


def test_branch_is_finite_up_to_Tc_and_returns_exact_limits_when_exp_underflows():
    Tc = 3.0
    for w in [1e-2, 4e-3, 1e-3, 1e-6, 1e-12, 1e-200]:
        vals = branch_eval(Tc - w, 0.5, 0.3, Tc)
        assert all(math.isfinite(v) for v in vals)
    assert branch_eval(Tc - 1e-6, 0.5, 0.3, Tc) == (0.3, 0.0, 0.0)


@pytest.mark.parametrize("kind", ["adjustable", "exponential", "constant"])
def test_analytic_derivatives_match_central_differences(kind):
    bp = boundary_params(kind=kind, Tc=3.0, mu0=0.6, mue=0.5, scale=1.7)
    bs = boundary_init(bp)
    for t in np.linspace(0.05, 2.7, 23):
        phi, phid, phidd = boundary_eval(t, bp, bs)
        h1, h2 = 1e-5, 1e-4
        fd1 = (boundary_eval(t + h1, bp, bs)[0] - boundary_eval(t - h1, bp, bs)[0]) / (2 * h1)
        fd2 = (boundary_eval(t + h2, bp, bs)[0] - 2 * phi + boundary_eval(t - h2, bp, bs)[0]) / h2**2
        assert fd1 == pytest.approx(phid, rel=1e-7, abs=1e-8)
        assert fd2 == pytest.approx(phidd, rel=1e-5, abs=1e-5)


def test_transition_derivatives_match_central_differences():
    bp = boundary_params()
    bs = boundary_init(bp)
    boundary_step(0.4, 0.0, bp, bs)
    assert bs[BS_M] == 1
    for t in np.linspace(0.41, 0.69, 15):
        phi, phid, phidd = boundary_eval(t, bp, bs)
        h1, h2 = 1e-5, 1e-4
        fd1 = (boundary_eval(t + h1, bp, bs)[0] - boundary_eval(t - h1, bp, bs)[0]) / (2 * h1)
        fd2 = (boundary_eval(t + h2, bp, bs)[0] - 2 * phi + boundary_eval(t - h2, bp, bs)[0]) / h2**2
        assert fd1 == pytest.approx(phid, rel=1e-7, abs=1e-8)
        assert fd2 == pytest.approx(phidd, rel=1e-5, abs=1e-5)


# ------------------------------------------------------------------------------------------------ eq. 8 run


@pytest.fixture(scope="module")
def small_error_run():
    bp = boundary_params()
    ts = np.arange(5001) * DT
    zs = np.full_like(ts, 0.01)
    return bp, ts, drive(bp, ts, zs)


def test_small_error_triggers_several_adjustments(small_error_run):
    bp, ts, r = small_error_run
    assert r["state"][BS_M] >= 3
    # the first adjustment starts at the first sample with t > 0 and shrinks mu0, mue by l_mu0, l_mue
    i0, before, after = r["triggers"][0]
    assert ts[i0] == DT
    assert after[BS_MU0] == pytest.approx(0.8 * 0.8) and after[BS_MUE] == pytest.approx(0.8 * 0.7)


def test_phi_is_continuous_along_the_run(small_error_run):
    _, _, r = small_error_run
    jumps = np.abs(np.diff(r["phi"]))
    bound = 1.1 * DT * np.maximum(np.abs(r["phid"][1:]), np.abs(r["phid"][:-1])) + 1e-3 * DT
    assert np.all(jumps <= bound)


def test_phi_dot_is_continuous_along_the_run(small_error_run):
    _, _, r = small_error_run
    jumps = np.abs(np.diff(r["phid"]))
    bound = 1.1 * DT * np.maximum(np.abs(r["phidd"][1:]), np.abs(r["phidd"][:-1])) + 1e-2 * DT
    assert np.all(jumps <= bound)


def test_phi_and_its_derivatives_match_at_each_transition_start_and_end(small_error_run):
    bp, ts, r = small_error_run
    dtk = bp[bd.BP_DT]
    assert r["triggers"]
    for i, before, after in r["triggers"]:
        tk = ts[i]
        old = np.array(boundary_eval(tk, bp, before))
        new = np.array(boundary_eval(tk, bp, after))
        np.testing.assert_allclose(new, old, rtol=1e-10, atol=1e-12)
        tend = tk + dtk
        left = np.array(boundary_eval(tend - 1e-10, bp, after))
        right = np.array(boundary_eval(tend, bp, after))
        np.testing.assert_allclose(left, right, rtol=1e-6, atol=1e-8)
    # Remark 3: Phi, Phi_dot and Phi_ddot all tend to their t >= Tc values (mue, 0, 0)
    Tc = bp[bd.BP_TC]
    st_final = r["state"]
    below = np.array(boundary_eval(Tc - 0.05, bp, st_final))
    np.testing.assert_allclose(below, [st_final[BS_MUE], 0.0, 0.0], rtol=0, atol=1e-15)
    assert below[1] != 0.0  # still on the branch, not the t >= Tc constant


def test_phi_stays_above_positive_floor(small_error_run):
    bp, _, r = small_error_run
    floor = boundary_floor(bp)
    assert floor == pytest.approx(0.1)
    assert np.all(r["phi"] >= floor)
    # the notes' trial: the boundary dipped to about 0.14 with a final mu_e of about 0.23
    assert r["phi"].min() == pytest.approx(0.1418, abs=1e-3)
    assert r["state"][BS_MUE] == pytest.approx(0.7 * 0.8**5)


def test_phi_equals_final_mue_after_Tc_and_final_state_is_admissible(small_error_run):
    bp, ts, r = small_error_run
    st_final = r["state"]
    after = ts >= bp[bd.BP_TC]
    assert np.all(r["phi"][after] == st_final[BS_MUE])
    assert np.all(r["phid"][after] == 0.0)
    assert st_final[BS_MU0] > st_final[BS_MUE] > bp[bd.BP_MUSTAR]


def test_adjustments_start_only_when_eq8_conditions_hold(small_error_run):
    bp, ts, r = small_error_run
    l, a, dtk, Tc = bp[bd.BP_L], bp[bd.BP_A], bp[bd.BP_DT], bp[bd.BP_TC]
    prev_end = -np.inf
    for i, _, _ in r["triggers"]:
        assert l * 0.01 < r["phi"][i]
        assert ts[i] + a * dtk < Tc
        assert ts[i] >= prev_end - 1e-12  # never during a transition
        prev_end = ts[i] + dtk
    # level-triggered: each new adjustment starts at the first sample where the previous one has ended
    starts = [ts[i] for i, _, _ in r["triggers"]]
    assert np.allclose(np.diff(starts), dtk, atol=1.01 * DT)


def test_time_condition_stops_adjustments_before_Tc():
    bp = boundary_params(l_mu0=0.95, l_mue=0.95)  # slow shrink: only t_k + a dt_k < Tc stops it
    ts = np.arange(5001) * DT
    r = drive(bp, ts, np.full_like(ts, 0.01))
    starts = np.array([ts[i] for i, _, _ in r["triggers"]])
    assert np.all(starts + 2.0 * 0.3 < 3.0)
    assert starts[-1] > 3.0 - 2.0 * 0.3 - 0.3  # the last one allowed by the time condition was taken
    assert r["state"][BS_NREFUSED] == 0
    mu0n, muen = 0.95 * r["state"][BS_MU0], 0.95 * r["state"][BS_MUE]
    assert mu0n > muen > bp[bd.BP_MUSTAR] and muen - dip_bound(mu0n) > bp[bd.BP_MUSTAR]


def test_floor_strengthening_refuses_adjustment_whose_branch_would_dip_below_mu_star(small_error_run):
    bp, _, r = small_error_run
    st_final = r["state"]
    assert st_final[BS_M] == 5
    mu0n, muen = 0.8 * st_final[BS_MU0], 0.8 * st_final[BS_MUE]
    assert mu0n > muen > bp[bd.BP_MUSTAR]  # printed eq. 8 alone would accept the 6th adjustment ...
    assert muen - dip_bound(mu0n) < bp[bd.BP_MUSTAR]  # ... whose branch would dip below mu_star
    assert st_final[BS_NREFUSED] > 0


def test_transition_quintic_undershoot_below_mu_star_is_refused():
    # found by a random search: the quintic dips below both endpoints and below the new branch's minimum
    kw = {
        "Tc": 2.277988317237428,
        "mu0": 1.8709121265548287,
        "mue": 0.02166822800730348,
        "l_mu0": 0.6203428094754863,
        "l_mue": 0.9246103796554317,
        "dt_k": 0.5971861051641301,
        "a": 1.05,
    }
    t = 1.6359062971942453
    refused = boundary_params(mu_star=0.01995, **kw)
    bs = boundary_init(refused)
    boundary_step(t, 0.0, refused, bs)
    assert bs[BS_M] == 0 and bs[BS_NREFUSED] == 1
    accepted = boundary_params(mu_star=0.0198, **kw)
    bs = boundary_init(accepted)
    boundary_step(t, 0.0, accepted, bs)
    assert bs[BS_M] == 1
    s = np.linspace(t, t + kw["dt_k"], 20001)
    vals = np.array([boundary_eval(x, accepted, bs)[0] for x in s])
    assert vals.min() < 0.01995  # the refusal above was necessary, not only conservative
    assert vals.min() >= boundary_floor(accepted)


def test_large_error_never_adjusts_and_follows_first_branch():
    bp = boundary_params()
    ts = np.arange(0, 5001) * DT
    r = drive(bp, ts, np.full_like(ts, 10.0))
    assert r["state"][BS_M] == 0
    expected = np.array([printed_branch(t, 0.8, 0.7, 3.0) for t in ts])
    np.testing.assert_allclose(r["phi"], expected, rtol=1e-13, atol=1e-15)


def test_adapt_off_never_adjusts_even_for_zero_error():
    bp = boundary_params(adapt=False)
    ts = np.arange(0, 3001) * DT
    r = drive(bp, ts, np.zeros_like(ts))
    assert r["state"][BS_M] == 0
    assert boundary_floor(bp) == pytest.approx(0.7 - dip_bound(0.8))


def test_step_returns_values_before_update_and_they_match_eval():
    bp = boundary_params()
    bs = boundary_init(bp)
    ref = boundary_eval(0.5, bp, bs)
    out = boundary_step(0.5, 0.0, bp, bs)
    assert bs[BS_M] == 1
    assert out == pytest.approx(ref[:2], rel=1e-14)
    assert boundary_eval(0.5, bp, bs)[:2] == pytest.approx(ref[:2], rel=1e-10)


# ------------------------------------------------------------------------------------------------ quintic


def test_transition_quintic_matches_bpoly_from_derivatives():
    rng = np.random.default_rng(3)
    s = np.linspace(0.0, 1.0, 101)
    for _ in range(20):
        y0, y1 = rng.normal(size=3), rng.normal(size=3)
        dt = rng.uniform(0.05, 1.0)
        c = transition_coeffs(*y0, *y1, dt)
        oracle = BPoly.from_derivatives(
            [0.0, 1.0], [[y0[0], dt * y0[1], dt**2 * y0[2]], [y1[0], dt * y1[1], dt**2 * y1[2]]]
        )
        np.testing.assert_allclose(np.polyval(c[::-1], s), oracle(s), rtol=1e-12, atol=1e-12)


def test_stored_transition_matches_bpoly_in_time_units():
    bp = boundary_params()
    bs = boundary_init(bp)
    tk, dtk = 0.9, bp[bd.BP_DT]
    old = branch_eval(tk, 0.8, 0.7, 3.0)
    boundary_step(tk, 0.0, bp, bs)
    new = branch_eval(tk + dtk, 0.64, 0.56, 3.0)
    oracle = BPoly.from_derivatives([tk, tk + dtk], [list(old), list(new)])
    for t in np.linspace(tk, tk + dtk * 0.999, 37):
        got = boundary_eval(t, bp, bs)
        assert got[0] == pytest.approx(oracle(t), rel=1e-11)
        assert got[1] == pytest.approx(oracle(t, 1), rel=1e-9, abs=1e-12)
        assert got[2] == pytest.approx(oracle(t, 2), rel=1e-8, abs=1e-10)


def test_transition_min_bound_is_a_tight_lower_bound():
    rng = np.random.default_rng(4)
    s = np.linspace(0.0, 1.0, 20001)
    for _ in range(200):
        c = rng.normal(size=6)
        true_min = np.polyval(c[::-1], s).min()
        lo = transition_min_bound(c)
        assert lo <= true_min + 1e-12
        assert lo >= true_min - 0.05 * max(1.0, np.abs(c).sum()) / 16


# ------------------------------------------------------------------------------------------------ dip


@pytest.mark.parametrize("mu0", [0.02, 0.2, 0.41, 0.8, 0.95, 0.999])
def test_dip_bound_matches_brute_force_maximum(mu0):
    u = np.linspace(0.0, 1.0, 2_000_001)[:-1]
    with np.errstate(over="ignore", under="ignore"):
        f = (u - mu0) * np.exp(1.0 - 1.0 / (1.0 - u))
    brute = max(f.max(), 0.0)
    assert dip_bound(mu0) == pytest.approx(brute, rel=1e-8, abs=1e-14)
    assert dip_bound(mu0) >= brute


def test_dip_bound_is_zero_for_mu0_at_least_one_and_branch_min_equals_mue_minus_dip():
    assert dip_bound(1.0) == 0.0 and dip_bound(1.3) == 0.0
    t = np.linspace(0.0, 3.0, 300001)[:-1]
    vals = np.array([branch_eval(x, 0.3, 0.25, 3.0)[0] for x in t])
    assert vals.min() == pytest.approx(0.25 - dip_bound(0.3), abs=1e-9)
    assert vals.min() >= 0.25 - dip_bound(0.3) - 1e-15


# ------------------------------------------------------------------------------------ eq. 9, constant, scale


def test_exponential_kind_matches_eq9_and_never_adjusts():
    bp = boundary_params(kind="exponential", mu0=0.8, mue=0.7, alpha=1.5, exp_final=0.25)
    bs = boundary_init(bp)
    for t in [0.0, 0.3, 1.0, 4.0, 20.0]:
        e = math.exp(-1.5 * t)
        phi, phid, phidd = boundary_eval(t, bp, bs)
        assert phi == pytest.approx((1.5 - 0.25) * e + 0.25, rel=1e-14)
        assert phid == pytest.approx(-1.5 * 1.25 * e, rel=1e-14)
        assert phidd == pytest.approx(1.5**2 * 1.25 * e, rel=1e-14)
        boundary_step(t, 0.0, bp, bs)
    assert bs[BS_M] == 0
    assert boundary_floor(bp) == 0.25


def test_constant_kind_is_mu0_plus_mue():
    bp = boundary_params(kind="constant", mu0=0.8, mue=0.7)
    bs = boundary_init(bp)
    for t in [0.0, 1.0, 3.0, 9.0]:
        assert boundary_eval(t, bp, bs) == (1.5, 0.0, 0.0)
        assert boundary_step(t, 0.0, bp, bs) == (1.5, 0.0)
    assert bs[BS_M] == 0 and boundary_floor(bp) == 1.5


@pytest.mark.parametrize("kind", ["adjustable", "exponential", "constant"])
def test_scale_multiplies_phi_and_both_derivatives_and_the_floor(kind):
    one = boundary_params(kind=kind)
    three = boundary_params(kind=kind, scale=3.0)
    b1, b3 = boundary_init(one), boundary_init(three)
    boundary_step(0.2, 0.0, one, b1)
    boundary_step(0.2, 0.0, three, b3)
    for t in [0.0, 0.25, 0.8, 2.0, 3.5]:
        np.testing.assert_allclose(
            boundary_eval(t, three, b3), 3.0 * np.array(boundary_eval(t, one, b1)), rtol=1e-14, atol=1e-300
        )
    assert boundary_floor(three) == pytest.approx(3.0 * boundary_floor(one))


def test_scaled_trigger_compares_error_with_scaled_phi():
    # unscaled Phi(0.1) ~ 1.44: l |z| = 1.54 blocks the adjustment, against 10 Phi it does not
    for scale, expected in [(1.0, 0), (10.0, 1)]:
        bp = boundary_params(scale=scale)
        bs = boundary_init(bp)
        boundary_step(0.1, 1.4, bp, bs)
        assert bs[BS_M] == expected


# ------------------------------------------------------------------------------------------------ property


@st.composite
def valid_params(draw):
    mu0 = draw(st.floats(0.2, 1.5))
    mue = draw(st.floats(0.05, mu0 * 0.999))
    return boundary_params(
        Tc=draw(st.floats(0.5, 5.0)),
        mu0=mu0,
        mue=mue,
        l=draw(st.floats(1.01, 2.0)),
        l_mu0=draw(st.floats(0.5, 0.95)),
        l_mue=draw(st.floats(0.5, 0.95)),
        a=draw(st.floats(1.1, 3.0)),
        dt_k=draw(st.floats(0.05, 1.0)),
        mu_star=draw(st.floats(0.01, mue * 0.999)),
    )


@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    bp=valid_params(), zlev=st.lists(st.floats(0.0, 3.0).map(lambda x: x**3 / 9.0), min_size=1, max_size=12)
)
def test_phi_never_below_floor_nor_non_finite_for_random_params_and_errors(bp, zlev):
    Tc = bp[bd.BP_TC]
    ts = np.arange(0.0, 1.2 * Tc, 2e-3)
    zs = np.asarray(zlev)[(np.arange(len(ts)) * len(zlev)) // len(ts)]
    r = drive(bp, ts, zs)
    floor = boundary_floor(bp)
    for key in ("phi", "phid", "phidd"):
        assert np.all(np.isfinite(r[key]))
    assert np.all(r["phi"] >= floor - 1e-12)
    for i, _, _ in r["triggers"]:
        assert bp[bd.BP_L] * zs[i] < r["phi"][i] and ts[i] + bp[bd.BP_A] * bp[bd.BP_DT] < Tc
    st_final = r["state"]
    if st_final[BS_M] > 0:
        assert st_final[BS_MU0] > st_final[BS_MUE] > bp[bd.BP_MUSTAR]
        assert r["phi"][ts >= Tc].min() > bp[bd.BP_MUSTAR]
    # between samples too: densely inside every transition
    for i, _, after in r["triggers"]:
        tk = ts[i]
        dense = np.linspace(tk, tk + bp[bd.BP_DT], 201)[:-1]
        assert min(boundary_eval(x, bp, after)[0] for x in dense) >= floor - 1e-12


@pytest.mark.parametrize("adapt", [False, True])
def test_channels_sharing_a_boundary_that_never_adjusts_share_its_values_bit_for_bit(adapt):
    """boundary_step_shared (issue 14): six channels on one parameter set; without adjustment they read one
    evaluation per t from the memo, and every value equals the channel's own boundary_step_at, bit for bit; with
    adjustment each channel keeps its own (different z, different branches)."""
    from blfquad.control.boundary import MEMO_SIZE, boundary_step_shared

    bp = bd.boundary_params(adapt=adapt)
    n = bd.BS_SIZE
    shared = np.concatenate([np.concatenate([bd.boundary_init(bp)] * 6), np.full(MEMO_SIZE, -np.inf)])
    own = np.concatenate([bd.boundary_init(bp)] * 6)
    rng = np.random.default_rng(1)
    memo = 6 * n
    for k in range(4000):
        t = k * 1e-3
        for i in range(6):
            z = abs(rng.normal(0.0, 0.05 * (i + 1)))
            a = boundary_step_shared(t, z, bp, 0, shared, i * n, memo)
            b = bd.boundary_step_at(t, z, bp, 0, own, i * n)
            assert (a[0].hex(), a[1].hex()) == (b[0].hex(), b[1].hex()), (t, i)
    assert np.array_equal(shared[:memo], own)
    assert (shared[memo] == 3.999) != adapt  # the memo is used (and last set at the last t) only without adjustment
    assert (own[bd.BS_M] > 0) == adapt  # with adjustment the channels' boundaries did adjust (each its own)
