"""The fuzzy self-tuning PID inference (FLS-PID baseline): scikit-fuzzy as oracle, the tables' symmetries."""

from __future__ import annotations

import math

import numpy as np
import pytest
import skfuzzy as fuzz

from blfquad.control.fuzzy import NB, PB, RULE_KD, RULE_KI, RULE_KP, SET_NAMES, ZO, fuzzy_gains

TABLES = {"kp": RULE_KP, "ki": RULE_KI, "kd": RULE_KD}
CENTRES = np.arange(-3.0, 4.0)

# scikit-fuzzy oracle: universe [-3, 3] with step 0.001, skfuzzy's centroid (piecewise linear between
# samples). Its only error is the sampling of the aggregated set's kinks between grid points, O(h^2): the
# largest difference seen on 600 random points is 7e-7.
SKF_STEP = 1e-3
SKF_TOL = 1e-5

UNI = np.linspace(-3.0, 3.0, int(round(6.0 / SKF_STEP)) + 1)
MF = np.array([fuzz.trimf(UNI, [c - 1.0, c, c + 1.0]) for c in CENTRES])  # 7 x N


def gains(e: float, ec: float) -> np.ndarray:
    out = np.empty(3)
    fuzzy_gains(e, ec, out)
    return out


def skfuzzy_oracle(e: float, ec: float, table: np.ndarray) -> float:
    """Mamdani inference written rule by rule with scikit-fuzzy's low-level API."""
    e = min(max(e, -3.0), 3.0)
    ec = min(max(ec, -3.0), 3.0)
    mu_e = np.array([fuzz.interp_membership(UNI, MF[i], e) for i in range(7)])
    mu_ec = np.array([fuzz.interp_membership(UNI, MF[j], ec) for j in range(7)])
    agg = np.zeros_like(UNI)
    for i in range(7):
        for j in range(7):
            w = np.fmin(mu_e[i], mu_ec[j])  # AND = min
            if w > 0.0:
                agg = np.fmax(agg, np.fmin(w, MF[table[i, j]]))  # min implication, max aggregation
    return float(fuzz.defuzz(UNI, agg, "centroid"))


def random_points(n: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-3.0, 3.0, size=(n, 2))


GRID = [(float(a), float(b)) for a in CENTRES for b in CENTRES]


@pytest.mark.parametrize("name", list(TABLES))
def test_agrees_with_scikit_fuzzy_on_random_inputs(name):
    k = list(TABLES).index(name)
    worst = 0.0
    for e, ec in random_points(200, seed=k):
        worst = max(worst, abs(gains(e, ec)[k] - skfuzzy_oracle(e, ec, TABLES[name])))
    assert worst < SKF_TOL, worst


@pytest.mark.parametrize("name", list(TABLES))
def test_agrees_with_scikit_fuzzy_at_grid_centres_and_half_points(name):
    k = list(TABLES).index(name)
    pts = (
        GRID
        + [(a + 0.5, b) for a, b in GRID if a < 3]
        + [(a + 0.5, b + 0.5) for a, b in GRID if a < 3 and b < 3]
    )
    for e, ec in pts:
        assert gains(e, ec)[k] == pytest.approx(skfuzzy_oracle(e, ec, TABLES[name]), abs=SKF_TOL), (e, ec)


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # skfuzzy.control under numpy 2
def test_agrees_with_scikit_fuzzy_control_api():
    """A few points through skfuzzy.control (its own rule engine: min AND, min implication, max aggregation).

    skfuzzy.control needs networkx, which is not a dependency of this project: skipped without it."""
    pytest.importorskip("networkx")
    from skfuzzy import control as ctrl

    e = ctrl.Antecedent(UNI, "e")
    ec = ctrl.Antecedent(UNI, "ec")
    outs = {n: ctrl.Consequent(UNI, n, defuzzify_method="centroid") for n in TABLES}
    for var in (e, ec, *outs.values()):
        for k, s in enumerate(SET_NAMES):
            var[s] = MF[k]
    rules = [
        ctrl.Rule(
            e[SET_NAMES[i]] & ec[SET_NAMES[j]], [outs[n][SET_NAMES[t[i, j]]] for n, t in TABLES.items()]
        )
        for i in range(7)
        for j in range(7)
    ]
    sim = ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))
    for x, y in random_points(12, seed=7):
        sim.input["e"] = x
        sim.input["ec"] = y
        sim.compute()
        ref = [sim.output[n] for n in TABLES]
        np.testing.assert_allclose(gains(x, y), ref, atol=SKF_TOL)


def dense_centroid(e: float, ec: float, table: np.ndarray, n: int = 200_001) -> float:
    """Independent numpy oracle: the same inference sampled on a 3e-5 grid, trapezoid integrals."""
    y = np.linspace(-3.0, 3.0, n)
    tri = np.maximum(0.0, 1.0 - np.abs(y[None, :] - CENTRES[:, None]))
    mu_e = np.maximum(0.0, 1.0 - np.abs(np.clip(e, -3, 3) - CENTRES))
    mu_ec = np.maximum(0.0, 1.0 - np.abs(np.clip(ec, -3, 3) - CENTRES))
    w = np.minimum(mu_e[:, None], mu_ec[None, :])
    agg = np.max(np.minimum(w[:, :, None], tri[table]), axis=(0, 1))
    return float(np.trapezoid(y * agg, y) / np.trapezoid(agg, y))


def test_closed_form_centroid_is_exact_against_dense_grid():
    for e, ec in random_points(6, seed=11):
        for k, t in enumerate(TABLES.values()):
            assert gains(e, ec)[k] == pytest.approx(dense_centroid(e, ec, t), abs=1e-8)


# -- claims of the rule base -------------------------------------------------------------------------------


def test_zero_error_zero_rate_gives_zo_zo_rule():
    """e = ec = 0 fires only rule (ZO, ZO): dKp = ZO -> 0, dKi = ZO -> 0, dKd = NS -> -1."""
    assert RULE_KP[ZO, ZO] == ZO and RULE_KI[ZO, ZO] == ZO
    np.testing.assert_allclose(gains(0.0, 0.0), [0.0, 0.0, -1.0], atol=1e-15)


def test_grid_centres_give_the_table_entry():
    """At a grid centre one rule fires fully: the output is its set's centroid (centre, +-8/3 for NB/PB)."""
    centroid_of_set = CENTRES.copy()
    centroid_of_set[NB], centroid_of_set[PB] = -8.0 / 3.0, 8.0 / 3.0
    for i, e in enumerate(CENTRES):
        for j, ec in enumerate(CENTRES):
            want = [centroid_of_set[t[i, j]] for t in TABLES.values()]
            np.testing.assert_allclose(gains(e, ec), want, atol=1e-14)


def test_outputs_bounded_and_inputs_clipped_to_universe():
    for e, ec in random_points(500, seed=3) * 2.0:
        g = gains(e, ec)
        assert np.all(np.abs(g) <= 8.0 / 3.0 + 1e-12)
        np.testing.assert_array_equal(g, gains(min(max(e, -3), 3), min(max(ec, -3), 3)))
    np.testing.assert_array_equal(gains(1e300, -1e300), gains(3.0, -3.0))
    assert np.all(np.isnan(gains(math.nan, 0.0))) and np.all(np.isnan(gains(0.0, math.nan)))


def test_continuous_in_the_inputs():
    for e, ec in random_points(100, seed=5):
        d = gains(e + 1e-7, ec - 1e-7) - gains(e, ec)
        assert np.all(np.abs(d) < 1e-5)


SYMMETRIES = {
    # name: (cell map on the table, output relation, input map)
    "odd": (lambda t: t[::-1, ::-1] == 6 - t, lambda g: -g, lambda e, ec: (-e, -ec)),
    "transpose": (lambda t: t.T == t, lambda g: g, lambda e, ec: (ec, e)),
    "even_in_ec": (lambda t: t[:, ::-1] == t, lambda g: g, lambda e, ec: (e, -ec)),
}


@pytest.mark.parametrize("sym", list(SYMMETRIES))
@pytest.mark.parametrize("name", list(TABLES))
def test_symmetries_implied_by_the_tables(name, sym):
    """Where a table is symmetric on a whole unit square of inputs, so is the inference there:
    odd: T[6-i, 6-j] = 6 - T[i, j] gives dK(-e, -ec) = -dK(e, ec) (dKp on 14 squares, dKi on 32);
    transpose: T[j, i] = T[i, j] gives dK(ec, e) = dK(e, ec) (dKp 20, dKi 14);
    even_in_ec: T[i, 6-j] = T[i, j] gives dK(e, -ec) = dK(e, ec) (dKd 10)."""
    cells, rel, imap = SYMMETRIES[sym]
    k = list(TABLES).index(name)
    ok = cells(TABLES[name])
    rng = np.random.default_rng(17)
    squares = [(i, j) for i in range(6) for j in range(6) if ok[i : i + 2, j : j + 2].all()]
    expected = {
        ("kp", "odd"): 14,
        ("ki", "odd"): 32,
        ("kp", "transpose"): 20,
        ("ki", "transpose"): 14,
        ("kd", "even_in_ec"): 10,
    }
    assert len(squares) == expected.get((name, sym), 0)
    for i, j in squares:
        for te, tc in rng.uniform(0.0, 1.0, size=(20, 2)):
            e, ec = CENTRES[i] + te, CENTRES[j] + tc
            assert gains(*imap(e, ec))[k] == pytest.approx(rel(gains(e, ec)[k]), abs=1e-12)
