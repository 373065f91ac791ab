"""scripts/actuator_lag.py (docs/actuator-lag.md): its phase-margin function against closed forms, and its
predicted rotor-lag limit of ftaqc against one measured here by bisection on short flights."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))

import actuator_lag as al  # noqa: E402


@pytest.mark.parametrize("k, tau", [(10.0, 0.05), (100.0, 0.017), (2.0, 0.0), (1000.0, 0.0005), (3000.0, 0.03)])
def test_phase_margin_of_integrator_with_lag(k, tau):
    """K/(s(1 + tau s)): omega_c from |L| = 1, i.e. omega_c^2 = (sqrt(1 + 4 K^2 tau^2) - 1)/(2 tau^2), and
    PM = 90 deg - atan(omega_c tau)."""
    s = 1j * al.W_GRID
    pm, wc = al.phase_margin(al.W_GRID, k / (s * (1.0 + tau * s)))
    wc_ref = k if tau == 0.0 else np.sqrt((np.sqrt(1.0 + 4.0 * k * k * tau * tau) - 1.0) / (2.0 * tau * tau))
    assert wc == pytest.approx(wc_ref, rel=1e-3)
    assert pm == pytest.approx(90.0 - np.degrees(np.arctan(wc_ref * tau)), abs=0.02)
    assert al.pm_integrator_lag(k, tau) == pytest.approx((pm, wc), rel=1e-3)


def test_phase_margin_of_integrator_with_delay():
    """K e^{-sT}/s: omega_c = K and PM = 90 deg - K T (in degrees); negative past K T = pi/2."""
    s = 1j * al.W_GRID
    for k, t in [(50.0, 0.01), (200.0, 0.005), (1000.0, 0.002)]:
        pm, wc = al.phase_margin(al.W_GRID, k * np.exp(-s * t) / s)
        assert wc == pytest.approx(k, rel=1e-3)
        assert pm == pytest.approx(90.0 - np.degrees(k * t), abs=0.05)


def test_phase_margin_without_crossover():
    s = 1j * al.W_GRID
    assert al.phase_margin(al.W_GRID, 1e-9 / (1.0 + s))[0] == float("inf")


def test_predicted_lag_limit_of_ftaqc_within_30_percent():
    """The limit the analysis predicts from one lag-free flight (R2 need model and replay) against the limit
    measured by bisection on 6-s flights (the breach comes at 0.26-0.40 s, docs/actuator-lag.md)."""
    d = al.design("ftaqc")
    base = al.base_theta(al.fly("ftaqc", al.lag_sets(0.0, 8.0)), d.h)
    predicted = {"R2 linear": al.predicted_lag_limit(d, base, 0.1), "replay": al.replay_limit(d, base, 0.1)}

    def breaks(tau: float) -> bool:
        return al.breach(al.flight_record(al.fly("ftaqc", al.lag_sets(tau, 6.0), log=False), "ftaqc"))

    lo, hi = 0.0, 0.06
    assert not breaks(lo) and breaks(hi)
    while hi - lo > 0.001:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if breaks(mid) else (mid, hi)
    measured = 0.5 * (lo + hi)
    for name, p in predicted.items():
        assert p is not None, name
        assert abs(p - measured) <= 0.3 * measured, (name, p, measured)
