"""The actuation figures (simulation/actuation.py) against a hand computation, scipy's Butterworth design and an
FFT of the same signal."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal

from blfquad.simulation import actuation as ac


def _fly_signal(f: np.ndarray, u1: np.ndarray, fmax: float, h: float, from_k: int = 0) -> dict:
    """Feed rotor commands f (n x 4, before the clip) and U_1 (n) through the accumulator, as the engine does."""
    acc = np.zeros(ac.AC_SIZE)
    ac.begin(float(from_k), h, acc, 0)
    clipped = np.clip(f, 0.0, fmax)
    for k in range(len(u1)):
        ac.accumulate(k, f[k], 0, clipped[k], float(u1[k]), fmax, acc, 0)
    sat = float(np.sum(np.any(clipped != f, axis=1)))
    return ac.decode(acc, sat, float(len(u1)))


def test_the_high_pass_is_scipys_butterworth():
    for edge, h in ((5.0, 1e-3), (5.0, 5e-3), (20.0, 1e-3)):
        b, a = scipy.signal.butter(2, edge, "high", fs=1.0 / h)
        b0, b1, b2, a1, a2 = ac.highpass(edge, h)
        assert np.allclose([b0, b1, b2], b, rtol=1e-12) and np.allclose([1.0, a1, a2], a, rtol=1e-12)
        if edge == ac.HF_EDGE_HZ:  # the compiled begin writes the same coefficients
            acc = np.zeros(ac.AC_SIZE)
            ac.begin(0.0, h, acc, 0)
            got = [*acc[ac.AC_HPB : ac.AC_HPB + 3], *acc[ac.AC_HPA : ac.AC_HPA + 2]]
            assert np.allclose(got, [b0, b1, b2, a1, a2], rtol=1e-14, atol=0.0)


def test_the_figures_are_the_hand_computation():
    rng = np.random.default_rng(7)
    h, n, fmax = 1e-3, 6000, 4.0
    f = 2.0 + rng.normal(0.0, 1.0, (n, 4))  # some below 0 N and above f_max
    u1 = 9.8 + rng.normal(0.0, 0.5, n)
    got = _fly_signal(f, u1, fmax, h)
    k0 = int(round(ac.START_S / h))
    c = np.clip(f, 0.0, fmax)[k0:]
    assert got["from_s"] == pytest.approx(ac.START_S)
    assert got["samples"] == n - k0
    assert got["commands_outside_limits"] == int(np.sum((f[k0:] < 0.0) | (f[k0:] > fmax)))
    assert got["saturated_samples"] == int(np.sum(np.any((f < 0.0) | (f > fmax), axis=1)))
    assert got["saturated_fraction"] == pytest.approx(got["saturated_samples"] / n)
    tv = np.sum(np.abs(np.diff(c, axis=0))) / (4.0 * (len(c) - 1) * h)
    assert got["rotor_tv_rate_n_per_s"] == pytest.approx(tv, rel=1e-12)
    assert got["u1_std"] == pytest.approx(np.std(u1[k0:]), rel=1e-9)
    assert got["control_energy_n2s"] == pytest.approx(h * np.sum(c * c), rel=1e-12)
    # white noise: the share above 5 Hz of a 500-Hz band is nearly all of it
    assert 0.97 < got["u1_hf_share"] <= 1.0


@pytest.mark.parametrize("low_hz, high_hz", [(0.5, 50.0), (1.0, 20.0), (0.2, 100.0)])
def test_the_high_frequency_share_agrees_with_an_fft(low_hz, high_hz):
    """Two tones, one below and one above 5 Hz: the filter's share within 3 points of the spectral split."""
    h, n = 1e-3, 62000
    t = np.arange(n) * h
    u1 = 9.8 + 1.0 * np.sin(2 * math.pi * low_hz * t) + 0.5 * np.sin(2 * math.pi * high_hz * t + 0.3)
    f = np.full((n, 4), 2.0)
    got = _fly_signal(f, u1, 4.0, h)
    k0 = int(round(ac.START_S / h))
    x = u1[k0:] - u1[k0:].mean()
    p = np.abs(np.fft.rfft(x)) ** 2
    freq = np.fft.rfftfreq(len(x), h)
    share = p[freq > ac.HF_EDGE_HZ].sum() / p[1:].sum()
    assert got["u1_hf_share"] == pytest.approx(share, abs=0.03)
    assert got["rotor_tv_rate_n_per_s"] == 0.0 and got["commands_outside_limits"] == 0


def test_a_flight_shorter_than_the_start_has_no_figures():
    got = _fly_signal(np.full((100, 4), 1.0), np.full(100, 9.8), 4.0, 1e-3)
    assert got["samples"] == 0 and got["u1_std"] is None and got["saturated_fraction"] == 0.0
