"""Claims of the paper's hysteretic quantizer (eqs. 4-5) checked on the discrete-time implementation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from blfquad.control.quantizer import (
    QS_CODE,
    QS_OUT,
    QS_SIZE,
    quantizer_delta,
    quantizer_init,
    quantizer_levels,
    quantizer_step,
)

# eq. 5 is checked up to floating-point rounding at the band edges: a few ulps of |u|
REL_TOL = 1e-12

rhos = st.floats(0.5, 0.99)
u_mins = st.floats(1e-3, 1.0)


def delta_of(rho: float) -> float:
    return (1.0 - rho) / (1.0 + rho)


def run(us: np.ndarray, rho: float, u_min: float) -> np.ndarray:
    qs = quantizer_init()
    return np.array([quantizer_step(float(u), rho, u_min, qs) for u in us])


def memoryless(us: np.ndarray, rho: float, u_min: float) -> np.ndarray:
    """A static quantizer with the same outputs: eq. 4's rising rows, no memory (fresh state each sample)."""
    return np.array([quantizer_step(float(u), rho, u_min, quantizer_init()) for u in us])


def changes(qs: np.ndarray) -> int:
    return int(np.count_nonzero(np.diff(qs)))


def assert_eq5(u: float, q: float, rho: float, u_min: float) -> None:
    a = abs(u)
    d = delta_of(rho)
    if a >= u_min:
        assert abs(q - u) <= d * a * (1.0 + REL_TOL), (u, q, rho, u_min)
    else:
        assert abs(q - u) <= u_min * (1.0 + REL_TOL), (u, q, rho, u_min)
    assert q * u >= 0.0, "Q(u) has the sign of u (or is 0)"


def assert_in_output_set(q: float, rho: float, u_min: float) -> None:
    """q is 0, +-u_n or +-u_n (1+delta) with u_n = rho^(1-n) u_min."""
    if q == 0.0:
        return
    a = abs(q)
    d = delta_of(rho)
    n0 = int(math.floor(math.log(a / u_min) / -math.log(rho))) + 1
    cands = []
    for n in range(max(1, n0 - 2), n0 + 3):
        un = rho ** (1 - n) * u_min
        cands += [un, un * (1 + d)]
    assert min(abs(a - c) / c for c in cands) < 1e-12, (q, rho, u_min)


# -- eq. 5 -----------------------------------------------------------------------------------------------


def signed_magnitudes():
    mag = st.floats(-4.0, 5.0).map(lambda e: 10.0**e)
    return st.tuples(st.sampled_from([-1.0, 1.0]), mag).map(lambda t: t[0] * t[1])


@settings(max_examples=200, deadline=None)
@given(
    rho=rhos,
    u_min=u_mins,
    u0=st.floats(-10.0, 10.0),
    steps=st.lists(st.floats(-1.0, 1.0), max_size=300),
    scale=st.floats(1e-4, 1.0),
)
def test_quantizer_error_bound_eq5_random_walk(rho, u_min, u0, steps, scale):
    u = u0 * u_min + np.cumsum(np.asarray(steps, dtype=float)) * scale * u_min * 10.0
    us = np.concatenate([[u0 * u_min], u])
    qs = quantizer_init()
    for x in us:
        q = quantizer_step(float(x), rho, u_min, qs)
        assert_eq5(float(x), q, rho, u_min)
        assert_in_output_set(q, rho, u_min)
        assert qs[QS_OUT] == q


@settings(max_examples=200, deadline=None)
@given(
    rho=rhos,
    u_min=u_mins,
    rel=st.lists(st.one_of(signed_magnitudes(), st.just(0.0)), min_size=1, max_size=200),
)
def test_quantizer_error_bound_eq5_random_jumps(rho, u_min, rel):
    """Jumps across many levels (|u| from 1e-4 u_min to 1e5 u_min) in one sample, sign changes, zeros."""
    qs = quantizer_init()
    for r in rel:
        x = r * u_min
        q = quantizer_step(x, rho, u_min, qs)
        assert_eq5(x, q, rho, u_min)
        assert_in_output_set(q, rho, u_min)


@settings(max_examples=100, deadline=None)
@given(
    rho=rhos,
    u_min=u_mins,
    n=st.integers(1, 60),
    frac=st.sampled_from([0.0, 1.0]),
    side=st.sampled_from([-1.0, 0.0, 1.0]),
    start=st.floats(-50.0, 50.0),
)
def test_quantizer_error_bound_eq5_at_band_edges(rho, u_min, n, frac, side, start):
    """Inputs exactly at (and one ulp around) the band edges u_n, u_n/(1+delta), u_n/(1-delta)."""
    d = delta_of(rho)
    un = quantizer_levels(rho, u_min, n)[-1]
    edge = [un, un / (1 + d), un / (1 - d)][n % 3] * (1.0 + frac * d)
    x = float(np.nextafter(edge, np.inf * side)) if side else edge
    qs = quantizer_init()
    for u in (start * u_min, x, -x, x):
        q = quantizer_step(u, rho, u_min, qs)
        assert_eq5(u, q, rho, u_min)
        assert_in_output_set(q, rho, u_min)


def test_quantizer_huge_tiny_zero_nan_inputs():
    rho, u_min = 0.9, 0.01
    qs = quantizer_init()
    for u in (1e300, -1.7e308, 1e-300, 0.0, -0.0, 5e-3, 1.0, 1.7e308):
        q = quantizer_step(u, rho, u_min, qs)
        assert math.isfinite(q)
        assert_eq5(u, q, rho, u_min)
    before = qs.copy()
    assert math.isnan(quantizer_step(math.nan, rho, u_min, qs))
    assert np.array_equal(qs, before), "NaN leaves the state unchanged"
    assert quantizer_step(math.inf, rho, u_min, qs) == math.inf
    assert quantizer_step(-math.inf, rho, u_min, qs) == -math.inf
    assert np.array_equal(qs, before)
    assert quantizer_step(0.0, rho, u_min, qs) == 0.0
    assert math.isnan(quantizer_step(1.0, 1.0, u_min, quantizer_init()))
    assert math.isnan(quantizer_step(1.0, rho, 0.0, quantizer_init()))


# -- the levels -------------------------------------------------------------------------------------------


@settings(max_examples=100, deadline=None)
@given(rho=rhos, u_min=u_mins)
def test_levels_are_rho_power_times_u_min(rho, u_min):
    lv = quantizer_levels(rho, u_min, 50)
    n = np.arange(1, 51)
    np.testing.assert_allclose(lv, rho ** (1.0 - n) * u_min, rtol=1e-14)
    assert lv[0] == u_min


@settings(max_examples=100, deadline=None)
@given(rho=rhos, u_min=u_mins)
def test_bands_tile(rho, u_min):
    """u_n (1+delta)/(1-delta) == u_{n+1}: the upper edge of u_n (1+delta)'s band is the next level."""
    d = quantizer_delta(rho)
    assert d == pytest.approx(delta_of(rho), rel=1e-15)
    lv = quantizer_levels(rho, u_min, 40)
    np.testing.assert_allclose(lv[:-1] * (1 + d) / (1 - d), lv[1:], rtol=1e-13)
    # and the falling edge of u_{n+1} is the rising edge of u_n (1+delta): u_{n+1}/(1+delta) == u_n/(1-delta)
    np.testing.assert_allclose(lv[1:] / (1 + d), lv[:-1] / (1 - d), rtol=1e-13)


def test_levels_rejects_bad_parameters():
    with pytest.raises(ValueError):
        quantizer_levels(1.0, 0.1, 3)
    with pytest.raises(ValueError):
        quantizer_levels(0.5, -0.1, 3)


def test_state_layout():
    qs = quantizer_init()
    assert qs.shape == (QS_SIZE,) and qs.dtype == np.float64
    assert qs[QS_CODE] == 0.0 and qs[QS_OUT] == 0.0


@pytest.mark.parametrize("rho,u_min", [(0.9, 0.1), (0.6, 1.0), (0.98, 0.003)])
def test_outputs_are_zero_or_signed_levels(rho, u_min):
    rng = np.random.default_rng(1)
    us = np.cumsum(rng.normal(size=5000)) * u_min
    for u, q in zip(us, run(us, rho, u_min), strict=True):
        assert_in_output_set(q, rho, u_min)
        assert_eq5(u, q, rho, u_min)


# -- the dead zone ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("rho,u_min", [(0.9, 0.1), (0.5, 1.0), (0.99, 0.001)])
def test_dead_zone_rising_stays_zero_up_to_u_min(rho, u_min):
    a = np.linspace(0.0, u_min * (1.0 - 1e-9), 2001)
    assert np.all(run(a, rho, u_min) == 0.0)
    qs = quantizer_init()
    for x in a:
        quantizer_step(float(x), rho, u_min, qs)
    assert quantizer_step(u_min * (1.0 + 1e-9), rho, u_min, qs) == u_min
    qs = quantizer_init()
    assert quantizer_step(-u_min * (1.0 + 1e-9), rho, u_min, qs) == -u_min


@pytest.mark.parametrize("rho,u_min", [(0.9, 0.1), (0.5, 1.0), (0.99, 0.001)])
def test_dead_zone_falling_returns_to_zero_only_below_u_min_over_1_plus_delta(rho, u_min):
    d = delta_of(rho)
    edge = u_min / (1.0 + d)
    down = np.linspace(3.0 * u_min, edge * (1.0 + 1e-9), 3001)
    q = run(down, rho, u_min)
    assert np.all(q != 0.0), "nonzero for |u| > u_min/(1+delta) while falling"
    assert q[-1] == u_min
    qs = quantizer_init()
    for x in down:
        quantizer_step(float(x), rho, u_min, qs)
    assert quantizer_step(edge * (1.0 - 1e-9), rho, u_min, qs) == 0.0


# -- hysteresis and switching -----------------------------------------------------------------------------


def switch_points(us: np.ndarray, q: np.ndarray, frm: float, to: float) -> list[float]:
    return [float(us[k]) for k in range(1, len(us)) if q[k - 1] == frm and q[k] == to]


@pytest.mark.parametrize("rho,u_min", [(0.9, 0.1), (0.7, 0.5)])
def test_hysteresis_rising_and_falling_switch_at_different_inputs(rho, u_min):
    d = delta_of(rho)
    up = np.linspace(0.0, 4.0 * u_min, 40001)
    us = np.concatenate([up, up[::-1]])
    q = run(us, rho, u_min)
    h = up[1] - up[0]
    # 0 <-> u_1: on at u_min rising, off at u_min/(1+delta) falling
    (on,) = switch_points(us, q, 0.0, u_min)
    (off,) = switch_points(us, q, u_min, 0.0)
    assert on == pytest.approx(u_min, abs=h) and off == pytest.approx(u_min / (1 + d), abs=h)
    # u_1 <-> u_1 (1+delta): up at u_1/(1-delta) rising, back at u_1 falling
    (up_sw,) = switch_points(us, q, u_min, u_min * (1 + d))
    (down_sw,) = switch_points(us, q, u_min * (1 + d), u_min)
    assert up_sw == pytest.approx(u_min / (1 - d), abs=h) and down_sw == pytest.approx(u_min, abs=h)
    assert on - off > 10 * h and up_sw - down_sw > 10 * h


@settings(max_examples=100, deadline=None)
@given(
    rho=rhos,
    u_min=u_mins,
    rel=st.lists(st.floats(-1e4, 1e4), max_size=50),
    c=st.floats(-1e4, 1e4),
    hold=st.integers(2, 50),
)
def test_constant_input_produces_no_further_output_changes(rho, u_min, rel, c, hold):
    us = np.array([r * u_min for r in rel] + [c * u_min] * hold)
    q = run(us, rho, u_min)
    tail = q[len(rel) :]
    assert changes(tail) == 0


@pytest.mark.parametrize("rho,u_min", [(0.9, 0.1), (0.8, 0.05)])
def test_noisy_slow_ramp_switches_less_than_memoryless_quantizer(rho, u_min):
    """A slow ramp 0 -> 20 u_min -> 0 with small measurement noise. The memoryless quantizer with the same
    outputs (eq. 4's rising rows applied to |u| alone) chatters at each threshold; the hysteretic one moves
    only when the noise exceeds the band width."""
    d = delta_of(rho)
    rng = np.random.default_rng(0)
    up = np.linspace(0.0, 20.0 * u_min, 20000)
    ramp = np.concatenate([up, up[::-1]])
    us = ramp + rng.normal(scale=0.1 * d * u_min, size=ramp.size)
    n_h = changes(run(us, rho, u_min))
    n_m = changes(memoryless(us, rho, u_min))
    assert n_h < n_m / 5


@pytest.mark.parametrize("rho,u_min", [(0.9, 0.1), (0.6, 1.0)])
def test_clean_monotone_ramp_switches_no_more_than_memoryless(rho, u_min):
    """On a clean rising ramp the hysteretic quantizer follows exactly the rising rows, as the static one
    does; on the way back it switches the same number of times at different inputs (the falling rows)."""
    up = np.linspace(0.0, 30.0 * u_min, 30000)
    q_h = run(up, rho, u_min)
    q_m = memoryless(up, rho, u_min)
    assert np.array_equal(q_h, q_m)
    us = np.concatenate([up, up[::-1]])
    assert changes(run(us, rho, u_min)) <= changes(memoryless(us, rho, u_min))


# ---- the level table of the hot path (issue 14): the same outputs and states, bit for bit ----------------------
def _both(us: np.ndarray, rho: float, u_min: float) -> tuple[list, list]:
    from blfquad.control.quantizer import quantizer_step_tab, quantizer_table

    table = quantizer_table(rho, u_min)
    a, b = quantizer_init(), quantizer_init()
    plain, tabled = [], []
    for u in us:
        plain.append((quantizer_step(float(u), rho, u_min, a), *a))
        tabled.append((quantizer_step_tab(float(u), rho, u_min, b, 0, table, 0), *b))
    return plain, tabled


@settings(max_examples=60, deadline=None)
@given(rho=rhos, u_min=u_mins, seed=st.integers(0, 2**31 - 1))
def test_the_level_table_gives_the_computed_outputs_and_states_bit_for_bit(rho, u_min, seed):
    rng = np.random.default_rng(seed)
    walk = np.cumsum(rng.normal(0.0, 0.3, 400)) * rng.choice([0.01, 1.0, 100.0])
    jumps = rng.choice([0.0, 1e-3, 1.0, 1e4, 1e12, 1e40, -1e40, 1e300], 100) * rng.normal(1.0, 0.1, 100)
    us = np.concatenate([walk, jumps, [0.0, -0.0, u_min, -u_min, np.nan, np.inf, -np.inf, 1.0]])
    plain, tabled = _both(us, rho, u_min)
    assert [tuple(float(v).hex() for v in row) for row in plain] == [tuple(float(v).hex() for v in r) for r in tabled]


def test_the_level_table_holds_the_levels_and_is_empty_for_refused_parameters():
    from blfquad.control.quantizer import QT_LEVELS, QT_N, QT_OK, TABLE_LEVELS, quantizer_table

    t = quantizer_table(0.9, 0.1)
    assert t[QT_OK] == 1.0 and t[QT_N] == TABLE_LEVELS
    assert np.array_equal(t[QT_LEVELS : QT_LEVELS + 40], quantizer_levels(0.9, 0.1, 40))
    assert quantizer_table(1.0, 0.1)[QT_OK] == 0.0 and quantizer_table(0.9, 0.0)[QT_OK] == 0.0
