"""Why ftaqc's barrier breaks with rotor lag and with sensing delay: loop analysis, predicted limits, and the
flights that measure them (docs/actuator-lag.md).

Usage: python scripts/actuator_lag.py [--out DIR] [--docs] [--quick]

Writes DIR/analysis.json (every figure with its source), DIR/margin_vs_tau.png and DIR/margin_vs_delay.png;
``--docs`` copies the two figures to docs/img/actuator-lag-tau.png and docs/img/actuator-lag-delay.png.

The analysis (numpy/scipy only) is of one channel of eqs. 18-38 linearised in the three regimes of eq. 37.
Writing eq. 37 as

    u = -(Delta / (1 - kappa)) * sigma(eta Delta / delta),   sigma(y) = y / sqrt(1 + y^2),

the law is the backstepping law -Delta/(1 - kappa) gated by a smooth sign of eta*Delta:

* R1, |eta Delta| << delta (the boundary layer): u ~ -K z2 with K = Delta^2 / ((1 - kappa) delta Phi2^2), the
  "effective gain" (thousands of 1/s in the start transient of theta);
* R2, eta Delta >> delta: u ~ -Delta/(1 - kappa), backstepping with the low gains k1, k2, kd/Phi2^2 and the
  feed-forward -xi_dot inside Delta;
* R3, eta Delta << -delta: u ~ +Delta/(1 - kappa) (rare; it pushes z2 back through zero).

Rotor lag: the breach is not a loss of stability but the feed-forward arriving late. In R2 the rate error obeys
E2(s) = H(s) N(s), H = (A/G - 1)/(s + c A/G), with N the input the channel needs (xi_dot - f, the equivalent
control of the lag-free flight), A the actuator, c = k2 + kd/Phi2^2 - Phi2_dot/Phi2 and G = 1 - kappa. The
prediction adds (H_tau - H_0) N to the lag-free flight's error and reads the barrier margin off it.

Sensing delay: the breach is a loss of stability of the x loop (its "actuator" is the closed attitude loop);
the frozen-time R2 loop along the lag-free flight gives the dominant closed-loop root sigma(t) + j omega(t),
and the predicted limit is the delay at which the oscillation's net growth over the barrier transient,
integral of sigma over [0, T_c], reaches zero.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = "paper"
CONTROLLERS = ("ftaqc", "ftaqc-lag")
AXES = ("x", "y", "z", "phi", "theta", "psi")

TAU_GRID_MS = list(range(0, 61, 1))
TAU_EXTRA_MS = list(range(62, 81, 2)) + [90, 100, 120]  # ftaqc-lag past the brief's grid, to find its limit
DELAY_GRID_MS = list(range(0, 41, 1))
SEEDS = (0, 1, 2)
W_GRID = np.logspace(-2, 4.5, 20000)  # rad/s


# ------------------------------------------------------------------------------------------------------------
# frequency-domain blocks (all analytic in s, so they can be evaluated at complex s for the root search)


def command_filter(s, wn: float, zeta: float):
    """Eq. 19: xi / alpha = wn^2 / (s^2 + 2 zeta wn s + wn^2)."""
    return wn * wn / (s * s + 2.0 * zeta * wn * s + wn * wn)


def first_order_lag(s, tau: float):
    """The rotor (thrust) lag 1 / (1 + tau s)."""
    return 1.0 / (1.0 + tau * s)


def transport_delay(s, d: float):
    """exp(-s d)."""
    return np.exp(-s * d)


def zoh_delay(s, h: float):
    """The zero-order hold of the 1-kHz controller, as its mean delay h/2."""
    return np.exp(-s * h / 2.0)


def phase_margin(w: np.ndarray, loop: np.ndarray) -> tuple[float, float]:
    """(phase margin [deg], crossover [rad/s]) of a loop gain sampled on w: the smallest margin over all gain
    crossovers |L| = 1 (log-log interpolation); (inf, nan) without a crossover. PM = 180 + arg L, wrapped to
    (-180, 180]."""
    mag = np.abs(loop)
    above = mag > 1.0
    idx = np.nonzero(above[:-1] != above[1:])[0]
    if len(idx) == 0:
        return float("inf"), float("nan")
    ph = np.unwrap(np.angle(loop))
    best = (float("inf"), float("nan"))
    for i in idx:
        f = -np.log(mag[i]) / (np.log(mag[i + 1]) - np.log(mag[i]))
        p = ph[i] + f * (ph[i + 1] - ph[i])
        wc = w[i] * (w[i + 1] / w[i]) ** f
        pm = (np.degrees(p) + 180.0) % 360.0
        if pm > 180.0:
            pm -= 360.0
        if pm < best[0]:
            best = (float(pm), float(wc))
    return best


def pm_integrator_lag(k: float, tau: float) -> tuple[float, float]:
    """Closed form for L = k / (s (1 + tau s)): omega_c from |L| = 1, PM = 90 deg - atan(omega_c tau)."""
    if tau == 0.0:
        return 90.0, k
    wc = np.sqrt((-1.0 + np.sqrt(1.0 + 4.0 * k * k * tau * tau)) / (2.0 * tau * tau))
    return float(90.0 - np.degrees(np.arctan(wc * tau))), float(wc)


# ------------------------------------------------------------------------------------------------------------
# one channel of the scheme, linearised


@dataclass
class Channel:
    """Gains of one channel (eqs. 19, 24, 25, 31, 37) and its operating point on the boundaries."""

    k1: float
    k2: float
    kd: float
    wn: float  # command filter of eq. 19
    zeta: float
    kappa: float
    phi1: float = 1.0
    phi1_dot: float = 0.0
    phi2: float = 1.0
    phi2_dot: float = 0.0
    compensation: bool = True

    def with_op(self, phi1, phi1_dot, phi2, phi2_dot) -> Channel:
        return Channel(self.k1, self.k2, self.kd, self.wn, self.zeta, self.kappa, float(phi1), float(phi1_dot),
                       float(phi2), float(phi2_dot), self.compensation)

    @property
    def c_eta(self) -> float:
        """d Delta / d z2 from kd eta and -z2 Phi2_dot/Phi2 at eta = 0."""
        return self.kd / self.phi2**2 - self.phi2_dot / self.phi2

    @property
    def c(self) -> float:
        """Large-signal (R2) rate gain of Delta: k2 + kd/Phi2^2 - Phi2_dot/Phi2."""
        return self.k2 + self.c_eta


def channel_law(s, ch: Channel, y_m, v_m, r, regime: str, gain: float | None = None, m=0.0):
    """The channel input u for measured position y_m, measured rate v_m and reference r (all transfer
    functions of s). regime "R1": u = -K z2 (eq. 37 in its boundary layer, K = gain); "R2": u = -Delta/(1-kappa)
    (eq. 37 outside it, Delta of eq. 31 linearised). m: the actuator-filter compensation of ftaqc-lag,
    q2 = m u with m = (F3 - 1)/(s + k2) (0 for ftaqc: q2 stays 0)."""
    e1 = y_m - r
    g = ch.phi1_dot / ch.phi1  # eq. 24's z1 Phi1_dot / Phi1
    f = command_filter(s, ch.wn, ch.zeta)
    mq = (f - 1.0) / (s + ch.k1) if ch.compensation else 0.0 * s  # q1 = mq alpha (eq. 25, q2 = 0 there)
    z1 = (e1 - mq * (-ch.k1 * e1 + s * r)) / (1.0 + mq * g)
    alpha = -ch.k1 * e1 + s * r + g * z1
    xi = f * alpha
    e2 = v_m - xi
    if regime == "R1":
        return -gain * e2 / (1.0 - gain * m)
    num = ch.k2 * e2 + (ch.phi2**2 / ch.phi1**2) * z1 + ch.c_eta * e2 - s * xi
    return -num / ((1.0 - ch.kappa) - ch.c_eta * m)


def loop_gain(s, ch: Channel, actuator, regime: str, gain=None, m=0.0, y_m=None, v_m=None):
    """Loop gain broken at the channel input: L = -C(s) A(s) / s^2, u = C y (double integrator plant)."""
    y_m = 1.0 + 0.0 * s if y_m is None else y_m
    v_m = s if v_m is None else v_m
    a = channel_law(s, ch, y_m, v_m, 0.0 * s, regime, gain, m)
    return -a * actuator / (s * s)


def closed_loop(s, ch: Channel, actuator, regime: str, gain=None, m=0.0):
    """y / r of the channel around its actuator (the attitude loop as the x channel's actuator)."""
    a = channel_law(s, ch, 1.0 + 0.0 * s, s, 0.0 * s, regime, gain, m)
    b = channel_law(s, ch, 0.0 * s, 0.0 * s, 1.0 + 0.0 * s, regime, gain, m)
    p = actuator / (s * s)
    return p * b / (1.0 - p * a)


def need_sensitivity(s, ch: Channel, actuator, m=0.0):
    """R2: E2 = H N, H = (A/G - 1)/(s + c A/G), G = (1 - kappa) - c_eta m: the raw rate error produced by the
    input the channel needs, N = xi_dot - f (outer loop left out: it acts below k1)."""
    g = (1.0 - ch.kappa) - ch.c_eta * m
    return (actuator / g - 1.0) / (s + ch.c * actuator / g)


def effective_gain(big_delta, kappa: float, delta: float, phi2):
    """Eq. 37's slope du/dz2 at eta = 0: Delta^2 / ((1 - kappa) delta Phi2^2)."""
    return np.asarray(big_delta) ** 2 / ((1.0 - kappa) * delta * np.asarray(phi2) ** 2)


def invert_eq37(u, z2, phi2, kappa: float, delta):
    """|Delta| from eq. 37's output u and eta = z2/(Phi2^2 - z2^2) (exact inversion; the log has no Delta)."""
    eta = z2 / np.maximum(phi2**2 - z2**2, 1e-12)
    a = (u * (1.0 - kappa)) ** 2
    e2 = np.maximum(eta * eta, 1e-300)
    x = (a * e2 + np.sqrt(a * a * e2 * e2 + 4.0 * e2 * a * np.asarray(delta) ** 2)) / (2.0 * e2)
    return np.sqrt(x)


def sized_delta(big_delta, w: float, phi2, kappa: float, delta_max: float):
    """ftaqc-lag's delta_i = min(Delta^2 / ((1 - kappa) w Phi2^2), delta_max), floored at 1e-12."""
    d = np.asarray(big_delta) ** 2 / ((1.0 - kappa) * w * np.asarray(phi2) ** 2)
    return np.maximum(np.minimum(d, delta_max), 1e-12)


def invert_eq37_sized(u, z2, phi2, kappa: float, w: float, delta_max: float):
    """|Delta| from eq. 37's output with ftaqc-lag's sized delta_i (bisection: |u| grows with |Delta|)."""
    eta = np.abs(z2) / np.maximum(phi2**2 - z2**2, 1e-12)
    target = np.abs(u)
    lo, hi = np.zeros_like(target), np.full_like(target, 1e4)
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        dl = sized_delta(mid, w, phi2, kappa, delta_max)
        val = eta * mid * mid / ((1.0 - kappa) * np.sqrt((eta * mid) ** 2 + dl * dl))
        low = val < target
        lo, hi = np.where(low, mid, lo), np.where(low, hi, mid)
    return 0.5 * (lo + hi)


def slope_stats(d, u, z2, phi2, i: int):
    """(|Delta|, eq. 37's slope at eta = 0) along a flight on channel i, with the controller's delta_i."""
    if d.rate_bw is None:
        dl = invert_eq37(u, z2, phi2, d.kappa, d.delta[i])
        return dl, effective_gain(dl, d.kappa, d.delta[i], phi2)
    dl = invert_eq37_sized(u, z2, phi2, d.kappa, d.rate_bw[i], d.delta_max[i])
    return dl, effective_gain(dl, d.kappa, sized_delta(dl, d.rate_bw[i], phi2, d.kappa, d.delta_max[i]), phi2)


# ------------------------------------------------------------------------------------------------------------
# the design's parameters, read from the resolved scenario (so that the analysis follows the preset)


@dataclass
class Design:
    controller: str
    h: float
    kappa: float
    ch: list  # six Channel
    delta: list
    att_wn: float
    att_zeta: float
    tau_n: float = 0.0
    act_wn: float = 150.0
    act_zeta: float = 0.8
    act_comp: bool = False
    rate_bw: list | None = None
    delta_max: list | None = None
    phi2_scale: list | None = None
    u_min: float = 0.1
    tc: float = 3.0
    mocap_period: float = 1.0 / 120.0
    vel_cutoff_hz: float = 15.0
    raw: dict | None = None


def design(controller: str, sets: list[str] | None = None) -> Design:
    from blfquad.simulation.runner import resolve

    cfg, g = resolve(SCENARIO, controller, list(sets or []) + ['sensor.kind="mocap"'])
    rho = cfg.quantizer.rho
    kappa = (1.0 - rho) / (1.0 + rho)
    chans = [
        Channel(g.k1[i], g.k2[i], g.kd[i], g.filter_wn[i], g.filter_damping[i], kappa, compensation=g.compensation)
        for i in range(6)
    ]
    d = Design(
        controller=controller,
        h=cfg.control_dt_s,
        kappa=kappa,
        ch=chans,
        delta=list(g.delta),
        att_wn=g.att_ref_wn,
        att_zeta=g.att_ref_damping,
        u_min=cfg.quantizer.u_min,
        tc=cfg.boundary.tc_s,
        mocap_period=1.0 / cfg.sensor.position_rate_hz,
        vel_cutoff_hz=cfg.sensor.velocity_cutoff_hz,
    )
    raw = {"k1": list(g.k1), "k2": list(g.k2), "kd": list(g.kd), "delta": list(g.delta),
           "filter_wn": list(g.filter_wn), "filter_damping": list(g.filter_damping), "kappa": kappa, "rho": rho,
           "u_min": cfg.quantizer.u_min, "att_ref_wn": g.att_ref_wn, "att_ref_damping": g.att_ref_damping,
           "control_dt_s": cfg.control_dt_s, "T_c": cfg.boundary.tc_s,
           "mocap_rate_hz": cfg.sensor.position_rate_hz, "velocity_cutoff_hz": cfg.sensor.velocity_cutoff_hz}
    if controller == "ftaqc-lag":
        from blfquad.scenarios.schema import assumed_delay, assumed_lag

        d.tau_n = assumed_lag(cfg)
        raw["assumed_sensing_delay_s"] = assumed_delay(cfg)
        d.act_wn, d.act_zeta = g.actuator_filter_wn, g.actuator_filter_damping
        d.act_comp = bool(g.actuator_compensation)
        d.rate_bw, d.delta_max, d.phi2_scale = list(g.rate_bandwidth), list(g.delta_max), list(g.phi2_scale)
        raw.update({"tau_n": d.tau_n, "k3": g.k3, "actuator_filter_wn": d.act_wn,
                    "actuator_filter_damping": d.act_zeta, "rate_bandwidth": d.rate_bw, "delta_max": d.delta_max,
                    "phi2_scale": d.phi2_scale})
    d.raw = raw
    return d


def actuator(s, d: Design, tau: float):
    """The delivered input over the channel input: ZOH, rotor lag, and for ftaqc-lag its actuator step, which
    transmits (1 + tau_n s) xi_3 with xi_3 = F3 v (docs/actuator-lag.md)."""
    a = zoh_delay(s, d.h) * first_order_lag(s, tau)
    if d.tau_n > 0.0:
        a = a * (1.0 + d.tau_n * s) * command_filter(s, d.act_wn, d.act_zeta)
    return a


def comp_m(s, d: Design, ch: Channel):
    """ftaqc-lag's q2 = m u, m = (F3 - 1)/(s + k2) (its item 2); 0 for ftaqc."""
    if d.tau_n > 0.0 and d.act_comp and ch.compensation:
        return (command_filter(s, d.act_wn, d.act_zeta) - 1.0) / (s + ch.k2)
    return 0.0 * s


def attitude_regime(d: Design, i: int) -> tuple[str, float | None]:
    """The regime that represents a channel inside the x loop: R2 for both controllers. ftaqc-lag's delta_i rule
    gives eq. 37 the slope omega_i only while the exogenous part of Delta dominates; for the part of Delta that
    the channel's own errors make (Delta ~ c z2) the gate's argument is (1 - kappa) omega_i / c, a constant, so
    the law is R2 scaled by sigma((1 - kappa) omega_i / c) <= 1 (docs/actuator-lag.md). R2 is the envelope."""
    return "R2", None


# ------------------------------------------------------------------------------------------------------------
# the x loop and its actuator (the closed attitude loop)


def x_actuator(s, d: Design, op_theta: Channel, tau: float):
    """u_1 -> x acceleration: the ZOH, the attitude-reference filter of phi_d, theta_d and the closed theta
    loop (x'' = g tan(theta) with tan(theta_d) = u_1/u_3)."""
    reg, gain = attitude_regime(d, 4)
    t_theta = closed_loop(s, op_theta, actuator(s, d, tau), reg, gain, comp_m(s, d, op_theta))
    return zoh_delay(s, d.h) * command_filter(s, d.att_wn, d.att_zeta) * t_theta


def mocap(s, d: Design, delay: float):
    """Position and velocity as motion capture gives them: latency D, a sample-and-hold at the mocap rate,
    the velocity as the difference of consecutive samples through the first-order low-pass."""
    ts = d.mocap_period
    wv = 2.0 * np.pi * d.vel_cutoff_hz
    return transport_delay(s, delay + ts / 2.0), s * transport_delay(s, delay + ts) / (1.0 + s / wv)


def x_loop(s, d: Design, op_x: Channel, op_theta: Channel, delay: float | None, tau: float = 0.0):
    """The x loop broken at u_1; delay None: ideal sensing, else motion capture with latency delay."""
    reg, gain = attitude_regime(d, 0)
    y_m, v_m = (1.0 + 0.0 * s, s) if delay is None else mocap(s, d, delay)
    return loop_gain(s, op_x, x_actuator(s, d, op_theta, tau), reg, gain, comp_m(s, d, op_x), y_m, v_m)


def dominant_root(fun, w_c: float) -> complex:
    """The closed-loop root of 1 + L(s) = 0 next to the gain crossover, to first order: one Newton step from
    s = j omega_c, s = j omega_c - (1 + L)/L' (exact as PM -> 0; deterministic and smooth in the parameters,
    where a full Newton search jumps between branches of the delay's infinitely many roots)."""
    s0 = 1j * w_c
    dl = (fun(s0 + 1e-6 * w_c) - fun(s0 - 1e-6 * w_c)) / (2e-6 * w_c)
    return s0 - (1.0 + fun(s0)) / dl


def x_growth(d: Design, ops_x: list, ops_th: list, times: np.ndarray, delay: float, tau: float = 0.0) -> dict:
    """Frozen-time R2 (ftaqc) or R1 (ftaqc-lag x) analysis of the x loop along the lag-free flight: PM(t),
    the dominant root sigma(t) + j omega(t), and the growth exponent integral of sigma over the times given."""
    s = 1j * W_GRID
    pms, wcs, sig, om = [], [], [], []
    for ox, ot in zip(ops_x, ops_th, strict=True):
        pm, wc = phase_margin(W_GRID, x_loop(s, d, ox, ot, delay, tau))
        root = dominant_root(lambda z, ox=ox, ot=ot: x_loop(z, d, ox, ot, delay, tau), wc) if np.isfinite(wc) else None
        pms.append(pm)
        wcs.append(wc)
        sig.append(np.nan if root is None else root.real)
        om.append(np.nan if root is None else root.imag)
    sig = np.asarray(sig)
    dt = float(times[1] - times[0]) if len(times) > 1 else 0.0
    return {"pm_deg": pms, "wc": wcs, "sigma": sig.tolist(), "omega": om,
            "growth": float(np.nansum(sig) * dt), "pm_min_deg": float(np.nanmin(pms)), "pm_end_deg": float(pms[-1])}


# ------------------------------------------------------------------------------------------------------------
# flights


def fly(controller: str, sets: list[str], seed: int | None = None, log: bool = True):
    from blfquad.simulation.runner import simulate

    return simulate(SCENARIO, controller=controller, sets=sets, seed=seed, log=log)


def flight_record(r, controller: str) -> dict:
    """Status, the barrier margins of the constraint monitor (min of the compensated and the raw errors), and
    the theta channel's rate margins from the log."""
    c = r.constraints
    mm = [v for v in (c["min_margin"], c["min_margin_raw"]) if v is not None]
    rec = {"status": r.status, "status_time_s": r.status_time_s, "min_margin": float(min(mm)) if mm else None,
           "violations": c["violations"], "first_violation_channel": c["first_violation_channel"]}
    if r.log is not None and r.log.shape[0]:
        rec.update(theta_margins(r))
    return rec


def theta_margins(r) -> dict:
    z2, p2 = r.column("z2_theta"), r.column("Phi2_theta")
    e2 = r.column("theta_dot") - r.column("xi_theta")
    m = np.minimum((p2 - np.abs(z2)) / p2, (p2 - np.abs(e2)) / p2)
    m = np.where(np.isfinite(m), m, -np.inf)
    k = int(np.argmin(m))
    return {"theta_rate_margin": float(m[k]), "theta_rate_margin_t_s": float(r.column("t")[k])}


def lag_sets(tau_s: float, duration: float) -> list[str]:
    return [f"duration_s={duration}", f"plant.motor_tau_s={tau_s}"]


def delay_sets(delay_s: float, duration: float, informed: bool = False) -> list[str]:
    s = [f"duration_s={duration}", 'sensor.kind="mocap"', f"sensor.position_latency_s={delay_s}"]
    if informed:
        s.append(f"nominal.sensing_delay_s={delay_s}")
    return s


def breach(rec: dict) -> bool:
    return rec["status"] != "ok" or rec["min_margin"] is None or rec["min_margin"] <= 0.0


def measured_limit(grid_ms: list, recs: list) -> dict:
    """The last grid value before the first breach and the first breach."""
    first = next((g for g, r in zip(grid_ms, recs, strict=True) if breach(r)), None)
    safe = [g for g in grid_ms if first is None or g < first]
    out = {"last_safe_ms": safe[-1] if safe else None, "first_breach_ms": first}
    if first is not None and safe:
        out["limit_ms"] = 0.5 * (safe[-1] + first)
    return out


# ------------------------------------------------------------------------------------------------------------
# the lag prediction from the lag-free flight


@dataclass
class Base:
    """The lag-free flight's signals on the theta channel: the need N = xi_dot - f, the raw rate error, Phi2."""

    t: np.ndarray
    need: np.ndarray
    e2: np.ndarray
    phi2: np.ndarray
    phi2_dot: np.ndarray
    u5: np.ndarray
    z2: np.ndarray
    xi_dot: np.ndarray


def base_theta(r, h: float) -> Base:
    t = r.column("t")
    thd = r.column("theta_dot")
    xi = r.column("xi_theta")
    u3 = r.column("U3")
    thdd = np.r_[np.diff(thd) / h, 0.0]  # U3[k] acts over [t_k, t_k+1]
    xid = np.r_[np.diff(xi) / h, 0.0]
    need = xid - (thdd - u3)  # xi_dot - f5, f5 = theta'' - U3 (coupling and disturbance)
    p2 = r.column("Phi2_theta")
    return Base(t, need, thd - xi, p2, np.gradient(p2, h), r.column("u5"), r.column("z2_theta"), xid)


def fft_filter(x: np.ndarray, h: float, resp) -> np.ndarray:
    """y = resp(s) x by FFT with zero padding (resp must be causal and stable)."""
    n = len(x)
    nf = 1 << int(np.ceil(np.log2(2 * n)))
    w = 2.0 * np.pi * np.fft.rfftfreq(nf, h)
    y = np.fft.irfft(np.fft.rfft(x, nf) * resp(1j * w), nf)
    return y[:n]


def lag_prediction(d: Design, base: Base, tau: float, window_s: float | None = None) -> dict:
    """Predicted raw rate error e2(t) = e2_0(t) + (H_tau - H_0) N and its barrier margin (theta)."""
    ch = operating_theta(d, base)
    def resp(s):
        m = comp_m(s, d, ch)
        return need_sensitivity(s, ch, actuator(s, d, tau), m) - need_sensitivity(s, ch, actuator(s, d, 0.0), m)

    e2 = base.e2 + fft_filter(base.need, d.h, resp)
    w = slice(None) if window_s is None else base.t <= window_s
    marg = (base.phi2[w] - np.abs(e2[w])) / base.phi2[w]
    k = int(np.argmin(marg))
    return {"margin": float(marg[k]), "t_s": float(base.t[w][k]), "peak_e2": float(np.max(np.abs(e2[w])))}


def replay(d: Design, base: Base, taus) -> np.ndarray:
    """The theta rate channel alone, with eq. 37 (and ftaqc-lag's sized delta_i, actuator step and q2) exactly,
    driven by the lag-free flight's need N(t), -xi_dot(t) and Phi2(t), through a rotor lag tau (all taus at
    once). Returns the barrier margin min_t (Phi2 - max(|e2|, |z2|))/Phi2 per tau. The outer loop, the RBF term
    and the quantizer are left out (the quantizer changes u by at most kappa, which eq. 37's 1/(1 - kappa)
    covers)."""
    from blfquad.control.command_filter import filter_params

    taus = np.atleast_1d(np.asarray(taus, dtype=float))
    ch = d.ch[4]
    h, kap = d.h, d.kappa
    n = len(base.t)
    xid = base.xi_dot
    decay = np.where(taus > 0.0, np.exp(-h / np.maximum(taus, 1e-12)), 0.0)
    e2 = np.full(len(taus), base.e2[0])
    dlv = np.zeros(len(taus))  # delivered input (the rotors start at hover: no pitch torque)
    q2 = np.zeros(len(taus))
    lead = d.tau_n > 0.0
    if lead:
        fp = filter_params(d.act_wn, d.act_zeta, h)
        x3 = np.zeros(len(taus))
        x3d = np.zeros(len(taus))
        am = np.zeros(len(taus))
        ea = np.exp(-h / d.tau_n)
        k3 = d.raw["k3"]
    ek2 = np.exp(-ch.k2 * h)
    w_rate = d.rate_bw[4] if d.rate_bw is not None else 0.0
    dmax = d.delta_max[4] if d.delta_max is not None else 0.0
    worst = np.full(len(taus), np.inf)
    np_err = np.seterr(all="ignore")  # a breached barrier makes e2 blow up; the margin is then recorded
    for k in range(n - 1):
        p2, p2d = base.phi2[k], base.phi2_dot[k]
        z2 = e2 - q2
        d2 = np.maximum(p2 * p2 - z2 * z2, 1e-9 * p2 * p2)
        eta = z2 / d2
        big = ch.k2 * e2 + ch.kd * eta - z2 * p2d / p2 - xid[k]
        if w_rate > 0.0:
            dl = np.maximum(np.minimum(big * big / ((1.0 - kap) * w_rate * p2 * p2), dmax), 1e-12)
        else:
            dl = d.delta[4]
        ed = eta * big
        v = -eta * big * big / ((1.0 - kap) * np.sqrt(ed * ed + dl * dl))
        worst = np.minimum(worst, (p2 - np.maximum(np.abs(e2), np.abs(z2))) / p2)
        u = v
        if lead:
            if k == 0:
                x3[:] = v
            z3 = am - x3
            u = am + d.tau_n * (x3d - k3 * z3)
            if d.act_comp:
                q2 = ek2 * q2 + (1.0 - ek2) / ch.k2 * (x3 - v)
            x3, x3d = fp[0] * x3 + fp[1] * x3d + fp[4] * v, fp[2] * x3 + fp[3] * x3d + fp[5] * v
            am = u + (am - u) * ea
        else:
            q2 = ek2 * q2
        dlv = u + (dlv - u) * decay
        e2 = e2 + h * (dlv - base.need[k])
    np.seterr(**np_err)
    return np.where(np.isfinite(worst), worst, -np.inf)


def replay_limit(d: Design, base: Base, hi: float = 0.3) -> float | None:
    """The rotor lag at which the replay's theta rate margin reaches zero."""
    grid = np.linspace(0.0, hi, 31)
    m = replay(d, base, grid)
    bad = np.nonzero(~(m > 0.0))[0]
    if len(bad) == 0 or bad[0] == 0:
        return None
    return solve_root(lambda tau: float(replay(d, base, [tau])[0]), grid[bad[0] - 1], grid[bad[0]], n_scan=2)


def operating_theta(d: Design, base: Base) -> Channel:
    """The theta channel at the instant of the largest need in the start transient."""
    w = base.t <= d.tc
    k = int(np.argmax(np.abs(base.need[w])))
    return d.ch[4].with_op(1.0, 0.0, base.phi2[k], base.phi2_dot[k])


def solve_root(fun, lo: float, hi: float, tol: float = 1e-5, n_scan: int = 13) -> float | None:
    """The first x in [lo, hi] where fun changes from > 0 to <= 0: a scan on n_scan points, then bisection in
    the first bracket; None if fun stays > 0 (or is not finite)."""
    xs = np.linspace(lo, hi, n_scan)
    prev = xs[0]
    if not fun(prev) > 0.0:
        return None
    for x in xs[1:]:
        if not fun(x) > 0.0:
            lo, hi = prev, x
            break
        prev = x
    else:
        return None
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if fun(mid) > 0.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def predicted_lag_limit(d: Design, base: Base, hi: float = 0.3) -> float | None:
    """The rotor lag at which the R2 model's theta rate margin reaches zero."""
    return solve_root(lambda tau: lag_prediction(d, base, tau)["margin"], 0.0, hi, n_scan=31)


def need_swing(base: Base, tc: float) -> dict:
    """The largest swing of the need between consecutive extrema in the start transient: its half amplitude
    N_hat, its half period and omega = pi / half period (the harmonic view of the prediction)."""
    w = base.t <= tc
    n = base.need[w]
    sm = np.convolve(n, np.ones(9) / 9.0, mode="same")
    dn = np.diff(sm)
    ext = np.nonzero(np.sign(dn[:-1]) != np.sign(dn[1:]))[0] + 1
    ext = np.r_[0, ext, len(sm) - 1]
    best = (0.0, 0, 1)
    for a, b in zip(ext[:-1], ext[1:], strict=True):
        if abs(sm[b] - sm[a]) > best[0]:
            best = (abs(sm[b] - sm[a]), a, b)
    swing, a, b = best
    half = float(base.t[w][b] - base.t[w][a])
    return {"swing": float(swing), "N_hat": float(swing / 2.0), "half_period_s": half,
            "omega": float(np.pi / half) if half > 0 else float("nan"),
            "from_t_s": float(base.t[w][a]), "to_t_s": float(base.t[w][b]),
            "phi2_at_end": float(base.phi2[w][b])}


def harmonic_limit(swing: dict, kappa: float) -> float | None:
    """|H(j omega)| N_hat = Phi2 with H ~ (j omega tau - kappa)/(j omega): tau* = sqrt((Phi2 w/N)^2 - kappa^2)/w."""
    a = (swing["phi2_at_end"] * swing["omega"] / swing["N_hat"]) ** 2 - kappa**2
    return float(np.sqrt(a) / swing["omega"]) if a > 0 else None


# ------------------------------------------------------------------------------------------------------------
# the analysis of part 1 and the grids of part 2


def operating_points(d: Design, r, channel: str, times: np.ndarray) -> list:
    """The channel's boundaries (Phi1, Phi1_dot, Phi2, Phi2_dot) from the lag-free flight at the given times."""
    i = AXES.index(channel)
    t = r.column("t")
    p1, p2 = r.column(f"Phi1_{channel}"), r.column(f"Phi2_{channel}")
    p1d, p2d = np.gradient(p1, d.h), np.gradient(p2, d.h)
    ks = np.clip(np.searchsorted(t, times), 0, len(t) - 1)
    return [d.ch[i].with_op(p1[k], p1d[k], p2[k], p2d[k]) for k in ks]


def theta_gain_stats(d: Design, base: Base, window_s: float) -> dict:
    """|Delta| (eq. 37 inverted) and the effective gain K = Delta^2/((1 - kappa) delta Phi2^2) on theta while
    the start transient lasts."""
    w = base.t <= window_s
    dl, k = slope_stats(d, base.u5[w], base.z2[w], base.phi2[w], 4)
    q = [10, 50, 90, 99]
    return {"window_s": window_s,
            "abs_Delta_percentiles": dict(zip(map(str, q), np.percentile(dl, q).tolist(), strict=True)),
            "K_percentiles": dict(zip(map(str, q), np.percentile(k, q).tolist(), strict=True)),
            "Phi2_range": [float(base.phi2[w].min()), float(base.phi2[w].max())]}


def theta_pm_curves(d: Design, base: Base, taus: np.ndarray, ks: dict) -> dict:
    """PM of the theta rate loop against tau: R1 at the effective gains ks, R2 at the operating point."""
    s = 1j * W_GRID
    ch = operating_theta(d, base)
    out = {"tau_s": taus.tolist(), "R1": {}, "R2": []}
    for name, k in ks.items():
        out["R1"][name] = [phase_margin(W_GRID, loop_gain(s, ch, actuator(s, d, t), "R1", k, comp_m(s, d, ch)))[0]
                           for t in taus]
    out["R2"] = [phase_margin(W_GRID, loop_gain(s, ch, actuator(s, d, t), "R2", None, comp_m(s, d, ch)))[0]
                 for t in taus]
    return out


def sizing_table(d: Design) -> dict:
    """ftaqc-lag's omega_i against the rule omega_i ~ c / T_i. T_act = -arg A(j omega_i)/omega_i is the effective
    delay of the channel's actuator at the chosen bandwidth (x, y: the closed attitude loop; z and the attitude:
    the actuator step, the rotor lag and the ZOH) and c_act = omega_i T_act (for omega/s e^{-sT}, PM = 90 deg - c,
    so c = pi/4 gives 45 deg). pm_deg, wc: the return ratio of the rate loop u = -omega_i z2 at the plant input,
    with ftaqc-lag's q2 compensation (which takes the actuator filter out of the loop eq. 37 closes); T_eq =
    (90 deg - PM)/omega_c. Also the slope eq. 37 really has where the cap delta_max binds (|Delta| above
    Phi2 sqrt((1 - kappa) omega_i delta_max)), at |Delta| = g for z."""
    out = {}
    op_theta = d.ch[4]
    s = 1j * W_GRID
    for i, name in enumerate(AXES):
        w = d.rate_bw[i]
        cases = {}
        for label, tau in (("tau=0", 0.0), ("tau=tau_n", d.tau_n), ("tau=60ms", 0.06)):
            if i < 2:
                a, m = x_actuator(s, d, op_theta, tau), 0.0 * s
            else:
                a, m = actuator(s, d, tau), comp_m(s, d, d.ch[i])
            pm, wc = phase_margin(W_GRID, w * a / (s * (1.0 - w * m)))
            t_act = float(-np.interp(np.log(w), np.log(W_GRID), np.unwrap(np.angle(a))) / w)
            cases[label] = {"T_act_s": t_act, "c_act": float(w * t_act), "pm_deg": pm, "wc": wc,
                            "T_eq_s": float(np.radians(90.0 - pm) / wc)}
        thr = float(np.sqrt((1.0 - d.kappa) * w * d.delta_max[i]))
        out[name] = {"omega": w, "delta_max": d.delta_max[i], "cap_binds_above_abs_Delta_over_Phi2": thr, **cases}
        if name == "z":
            out[name]["slope_at_abs_Delta_g_Phi2_0.7_and_1.5"] = [
                float(effective_gain(9.81, d.kappa, d.delta_max[i], p)) for p in (0.7, 1.5)]
    return out


def yaw_stats(d: Design, r) -> dict:
    """Why ftaqc's yaw error persists: |Delta_6|, eq. 37's slope on yaw and how often |u6| sits in the
    quantizer's dead zone u_min (after the start transient)."""
    t = r.column("t")
    w = t > d.tc
    u6, z2, p2 = r.column("u6")[w], r.column("z2_psi")[w], r.column("Phi2_psi")[w]
    dl, k = slope_stats(d, u6, z2, p2, 5)
    return {"after_s": d.tc, "abs_Delta_median": float(np.median(dl)), "K_median": float(np.median(k)),
            "abs_u6_median": float(np.median(np.abs(u6))),
            "fraction_abs_u6_below_u_min": float(np.mean(np.abs(u6) < d.u_min)),
            "u_min": d.u_min, "rmsvte_psi": r.metrics["psi"]["rmsvte"]}


def git_state() -> str:
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                             check=False).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "src"], cwd=ROOT, capture_output=True, text=True,
                               check=False).stdout.strip()
        return rev + (" (src modified in the working tree)" if dirty else "")
    except OSError:
        return "unknown"


def thrust_chatter(r, after_s: float = 1.0) -> dict:
    """How hard U_1 works: its spread and the time it sits on the thrust clamp (the z loop as a relay)."""
    t = r.column("t")
    u1 = r.column("U1")[t > after_s]
    lo, hi = float(u1.min()), float(u1.max())
    return {"U1_std": float(u1.std()), "U1_p1": float(np.percentile(u1, 1)), "U1_p99": float(np.percentile(u1, 99)),
            "fraction_at_clamp": float(np.mean((u1 <= lo + 1e-9) | (u1 >= hi - 1e-9))) if hi > lo else 0.0}


def x_loop_limit(d: Design, ops: tuple, times: np.ndarray, mode: str, hi: float = 0.12) -> float | None:
    """The lag (mode "tau", ideal sensing) or the latency (mode "delay", motion capture) at which the x loop's
    growth exponent reaches zero."""
    ox, ot = ops
    def fun(v):
        return -(x_growth(d, ox, ot, times, None, v) if mode == "tau" else x_growth(d, ox, ot, times, v))["growth"]

    return solve_root(fun, 0.0, hi, 2e-4, n_scan=25)


def run(out: Path, quick: bool = False) -> dict:
    t0 = time.time()
    duration = 20.0
    tau_ms = TAU_GRID_MS[::5] if quick else TAU_GRID_MS
    delay_ms = DELAY_GRID_MS[::5] if quick else DELAY_GRID_MS
    seeds = SEEDS[:1] if quick else SEEDS
    extra = [] if quick else TAU_EXTRA_MS
    res = {"source": "python scripts/actuator_lag.py" + (" --quick" if quick else ""), "git": git_state(),
           "scenario": SCENARIO, "flight_duration_s": duration, "designs": {}, "flights": {}, "analysis": {},
           "limits": {}}
    designs = {c: design(c) for c in CONTROLLERS}
    for c, d in designs.items():
        res["designs"][c] = d.raw

    # ---- (b) flights -----------------------------------------------------------------------------------
    print("flying the lag grid ...", flush=True)
    lag = {c: [flight_record(fly(c, lag_sets(t / 1000.0, duration)), c) for t in tau_ms] for c in CONTROLLERS}
    lag_extra = [flight_record(fly("ftaqc-lag", lag_sets(t / 1000.0, duration)), "ftaqc-lag") for t in extra]
    res["flights"]["lag"] = {"tau_ms": tau_ms, "sets": "plant.motor_tau_s", **lag,
                             "ftaqc-lag_extra": {"tau_ms": extra, "records": lag_extra}}
    print("flying the delay grid ...", flush=True)
    dly = {}
    for c in CONTROLLERS:
        dly[c] = {str(sd): [flight_record(fly(c, delay_sets(D / 1000.0, duration), seed=sd), c) for D in delay_ms]
                  for sd in seeds}
    dly["ftaqc-lag-informed"] = {
        str(sd): [flight_record(fly("ftaqc-lag", delay_sets(D / 1000.0, duration, True), seed=sd), "ftaqc-lag")
                  for D in delay_ms] for sd in seeds}
    res["flights"]["delay"] = {"delay_ms": delay_ms, "sets": 'sensor.kind="mocap", sensor.position_latency_s',
                               "informed_sets": "... and nominal.sensing_delay_s = the latency", **dly}

    # ---- (a) analysis ----------------------------------------------------------------------------------
    print("analysis ...", flush=True)
    taus = np.arange(0.0, 0.1255, 0.0025)
    ds = np.arange(0.0, 0.0605, 0.005)
    ana = res["analysis"]
    for c, d in designs.items():
        r0 = fly(c, lag_sets(0.0, duration))
        base = base_theta(r0, d.h)
        a = {}
        a["theta_operating_point"] = {**theta_gain_stats(d, base, 1.0),
                                      "source": "lag-free flight, eq. 37 inverted from u5, z2_theta, Phi2_theta"}
        ch = operating_theta(d, base)
        a["theta_operating_point"]["R2_channel"] = {"Phi2": ch.phi2, "Phi2_dot": ch.phi2_dot, "c": ch.c}
        kq = a["theta_operating_point"]["K_percentiles"]
        ks = {"K50": kq["50"], "K90": kq["90"]}
        if d.rate_bw is not None:
            ks = {"omega_theta": d.rate_bw[4], **ks}
        a["pm_vs_tau"] = {**theta_pm_curves(d, base, taus, ks), "gains": ks,
                          "source": "theta_pm_curves: L = -C A / s^2 at the theta operating point, R1 and R2"}
        preds = [lag_prediction(d, base, t) for t in taus]
        a["r2_margin_vs_tau"] = {"tau_s": taus.tolist(), "margin": [p["margin"] for p in preds],
                                 "peak_e2": [p["peak_e2"] for p in preds], "t_s": [p["t_s"] for p in preds],
                                 "source": "lag_prediction: e2_0 + (H_tau - H_0) N on theta (R2, linear)"}
        a["r2_lag_limit_s"] = predicted_lag_limit(d, base, 0.4)
        a["replay_margin_vs_tau"] = {"tau_s": taus.tolist(), "margin": replay(d, base, taus).tolist(),
                                     "source": "replay: the theta rate channel with eq. 37 exactly, driven by N(t)"}
        a["replay_lag_limit_s"] = replay_limit(d, base, 0.4)
        sw = need_swing(base, d.tc)
        a["need_swing"] = {**sw, "source": "need_swing on N = xi_dot - f of the lag-free flight (theta)"}
        a["harmonic_lag_limit_s"] = harmonic_limit(sw, d.kappa)
        # the x loop along the lag-free flights: against tau (ideal sensing) and against D (mocap)
        times = np.arange(0.05, d.tc + 1e-9, 0.05)
        ops_i = (operating_points(d, r0, "x", times), operating_points(d, r0, "theta", times))
        rm = fly(c, delay_sets(0.0, duration))
        ops_m = (operating_points(d, rm, "x", times), operating_points(d, rm, "theta", times))
        src = ("x_growth: frozen-time x loop (closed theta loop as its actuator{}) along the lag-free flight; "
               "growth = integral of sigma over [0, T_c]")
        for key, grid, ops, mode in (("x_loop_vs_tau", taus[::2], ops_i, "tau"),
                                     ("x_loop_vs_delay", ds, ops_m, "delay")):
            rows = [x_growth(d, *ops, times, None, float(v)) if mode == "tau" else x_growth(d, *ops, times, float(v))
                    for v in grid]
            a[key] = {"values_s": grid.tolist(), "times_s": times.tolist(), "growth": [rw["growth"] for rw in rows],
                      "pm_min_deg": [rw["pm_min_deg"] for rw in rows], "pm_end_deg": [rw["pm_end_deg"] for rw in rows],
                      "regime": attitude_regime(d, 0),
                      "source": src.format(", ideal sensing" if mode == "tau" else ", motion capture")}
            a[key]["limit_s"] = x_loop_limit(d, ops, times, mode)
            a[key]["frozen_pm_first_negative_s"] = next(
                (float(v) for v, rw in zip(grid, rows, strict=True) if rw["pm_min_deg"] <= 0.0), None)
        a["thrust_chatter"] = {"ideal": thrust_chatter(r0), "mocap_D0": thrust_chatter(rm),
                               "mocap_D30ms": thrust_chatter(fly(c, delay_sets(0.03, duration)))}
        ana[c] = a
        print(f"  {c}: theta barrier R2 {a['r2_lag_limit_s']}, replay {a['replay_lag_limit_s']}, "
              f"x loop tau {a['x_loop_vs_tau']['limit_s']}, x loop D {a['x_loop_vs_delay']['limit_s']}", flush=True)
    ana["sizing"] = {**sizing_table(designs["ftaqc-lag"]), "source": "sizing_table (ftaqc-lag; the theta loop as "
                     "the x actuator is its rate loop omega_theta)"}
    ana["yaw"] = {c: yaw_stats(designs[c], fly(c, lag_sets(0.0, duration))) for c in CONTROLLERS}
    ana["pm_closed_form_check"] = {"L": "10/(s(1+0.05 s))", "closed_form": pm_integrator_lag(10.0, 0.05),
                                   "numeric": phase_margin(W_GRID, 10.0 / (1j * W_GRID * (1 + 0.05j * W_GRID)))}

    # ---- (c) limits: the predicted limit is the first mechanism to fail -------------------------------
    for c in CONTROLLERS:
        a = ana[c]
        ml = measured_limit(tau_ms, lag[c])
        if c == "ftaqc-lag" and ml["first_breach_ms"] is None and extra:
            ml = measured_limit(tau_ms + extra, lag[c] + lag_extra)
        mech = {"theta_rate_barrier_replay": a["replay_lag_limit_s"], "x_loop_stability": a["x_loop_vs_tau"]["limit_s"]}
        known = {k: v for k, v in mech.items() if v is not None}
        first = min(known, key=known.get) if known else None
        lim = {"lag": {"predicted_s": known.get(first), "mechanism": first, "mechanisms_s": mech,
                       "theta_rate_barrier_R2_linear_s": a["r2_lag_limit_s"],
                       "theta_rate_barrier_harmonic_s": a["harmonic_lag_limit_s"], "measured": ml}}
        per_seed = {str(sd): measured_limit(delay_ms, dly[c][str(sd)]) for sd in seeds}
        lim["delay"] = {"predicted_s": a["x_loop_vs_delay"]["limit_s"], "mechanism": "x_loop_stability",
                        "measured_per_seed": per_seed}
        if c == "ftaqc-lag":
            lim["delay_informed"] = {str(sd): measured_limit(delay_ms, dly["ftaqc-lag-informed"][str(sd)])
                                     for sd in seeds}
        mm = ml.get("limit_ms")
        for key in ("predicted_s", "theta_rate_barrier_R2_linear_s", "theta_rate_barrier_harmonic_s"):
            p = lim["lag"][key]
            if p is not None and mm is not None:
                lim["lag"][key[:-2] + "_error_pct"] = 100.0 * (1000.0 * p - mm) / mm
        lims = [v["limit_ms"] for v in per_seed.values() if v.get("limit_ms") is not None]
        if lims:
            lim["delay"]["measured_median_ms"] = float(np.median(lims))
            p = lim["delay"]["predicted_s"]
            if p is not None:
                lim["delay"]["error_pct_vs_median"] = 100.0 * (1000.0 * p - np.median(lims)) / np.median(lims)
        res["limits"][c] = lim
    res["wall_time_s"] = time.time() - t0
    return res


# ------------------------------------------------------------------------------------------------------------
# figures


def _clip(v):
    return np.clip(np.asarray([np.nan if x is None else x for x in v], dtype=float), -1.0, 1.0)


def plot(res: dict, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colors = {"ftaqc": "tab:red", "ftaqc-lag": "tab:blue"}
    lag = res["flights"]["lag"]
    fig, (ax, bx, cx) = plt.subplots(3, 1, figsize=(8, 11), sharex=True, gridspec_kw={"height_ratios": [3, 2, 1.3]})
    for c in CONTROLLERS:
        a = res["analysis"][c]
        xa = a["x_loop_vs_tau"]
        cx.plot(1000 * np.asarray(xa["values_s"]), xa["growth"], "-", color=colors[c],
                label=f"{c}: x loop, growth exponent (integral of sigma over [0, T_c])")
        tm = np.asarray(lag["tau_ms"], float)
        recs = lag[c]
        tms, rr = tm, recs
        if c == "ftaqc-lag" and lag["ftaqc-lag_extra"]["tau_ms"]:
            tms = np.r_[tm, lag["ftaqc-lag_extra"]["tau_ms"]]
            rr = recs + lag["ftaqc-lag_extra"]["records"]
        ax.plot(tms, _clip([r["min_margin"] for r in rr]), "o", ms=3, color=colors[c],
                label=f"{c}: simulated, min margin (all barriers)")
        ax.plot(tms, _clip([r["theta_rate_margin"] for r in rr]), "-", lw=1, color=colors[c], alpha=0.5,
                label=f"{c}: simulated, theta rate barrier")
        p = a["replay_margin_vs_tau"]
        ax.plot(1000 * np.asarray(p["tau_s"]), _clip(p["margin"]), "--", lw=2, color=colors[c],
                label=f"{c}: predicted, theta rate barrier (replay)")
        if c == "ftaqc":
            p = a["r2_margin_vs_tau"]
            ax.plot(1000 * np.asarray(p["tau_s"]), _clip(p["margin"]), ":", lw=2, color=colors[c],
                    label=f"{c}: predicted, theta rate barrier (R2 linear)")
        lim = res["limits"][c]["lag"]
        if lim["predicted_s"] is not None and lim["predicted_s"] < 0.125:
            ax.axvline(1000 * lim["predicted_s"], color=colors[c], ls="-.", lw=1.2,
                       label=f"{c}: predicted limit {1000 * lim['predicted_s']:.1f} ms ({lim['mechanism']})")
        pmc = a["pm_vs_tau"]
        for name, v in pmc["R1"].items():
            bx.plot(1000 * np.asarray(pmc["tau_s"]), v, ls="-" if name.startswith("K") else "-.", color=colors[c],
                    alpha=0.4 if name == "K90" else 0.8,
                    label=f"{c}: R1 (boundary layer), {name} = {pmc['gains'][name]:.3g}/s")
        bx.plot(1000 * np.asarray(pmc["tau_s"]), pmc["R2"], "--", color=colors[c], label=f"{c}: R2 (-Delta/(1-kappa))")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_ylabel("barrier margin (Phi - |z|)/Phi")
    ax.set_ylim(-1.0, 1.0)
    ax.set_title("Rotor lag: barrier margin, prediction and simulation (paper preset, 20-s flights)")
    ax.legend(fontsize=7, loc="lower left")
    bx.axhline(0.0, color="k", lw=0.8)
    bx.set_ylim(-100, 100)
    bx.set_ylabel("PM, theta rate loop [deg]")
    bx.legend(fontsize=7, loc="lower right")
    cx.axhline(0.0, color="k", lw=0.8)
    cx.set_xlabel("rotor lag tau [ms]")
    cx.set_ylabel("x loop growth")
    cx.legend(fontsize=7, loc="lower right")
    ax.set_xlim(0, 125)
    fig.tight_layout()
    p1 = out / "margin_vs_tau.png"
    fig.savefig(p1, dpi=120)
    plt.close(fig)

    dl = res["flights"]["delay"]
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(8, 8), sharex=True)
    dm = np.asarray(dl["delay_ms"], float)
    assumed = 1000 * res["designs"]["ftaqc-lag"].get("assumed_sensing_delay_s", 0.0)
    for key, col, lab in (("ftaqc", colors["ftaqc"], "ftaqc"),
                          ("ftaqc-lag", colors["ftaqc-lag"], f"ftaqc-lag (preset: assumes {assumed:g} ms)"),
                          ("ftaqc-lag-informed", "tab:green", "ftaqc-lag, told the delay")):
        for j, (sd, recs) in enumerate(dl[key].items()):
            ax.plot(dm, _clip([r["min_margin"] for r in recs]), "o-", ms=3, lw=0.8, color=col, alpha=0.9 - 0.25 * j,
                    label=f"{lab}: simulated, seed {sd}")
    for c in CONTROLLERS:
        p = res["limits"][c]["delay"]["predicted_s"]
        if p is not None:
            ax.axvline(1000 * p, color=colors[c], ls="--", lw=1.5, label=f"{c}: predicted limit {1000 * p:.1f} ms")
        xa = res["analysis"][c]["x_loop_vs_delay"]
        xd = 1000 * np.asarray(xa["values_s"])
        bx.plot(xd, xa["growth"], "-", color=colors[c], label=f"{c}: growth exponent (integral of sigma over [0, T_c])")
        bx.plot(xd, np.asarray(xa["pm_end_deg"]) / 10.0, ":", color=colors[c],
                label=f"{c}: x-loop PM at t = T_c [deg/10]")
        bx.plot(xd, np.asarray(xa["pm_min_deg"]) / 10.0, "-.", color=colors[c], alpha=0.6,
                label=f"{c}: x-loop frozen PM, worst t [deg/10]")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_ylim(-1.0, 1.0)
    ax.set_ylabel("barrier margin (Phi - |z|)/Phi")
    ax.set_title("Mocap latency: barrier margin, prediction and simulation (paper preset, 20-s flights)")
    ax.legend(fontsize=7, loc="lower left")
    bx.axhline(0.0, color="k", lw=0.8)
    bx.set_xlabel("position latency D [ms]")
    bx.set_ylabel("x loop")
    bx.legend(fontsize=7, loc="lower left")
    bx.set_xlim(0, 60)
    fig.tight_layout()
    p2 = out / "margin_vs_delay.png"
    fig.savefig(p2, dpi=120)
    plt.close(fig)
    return [p1, p2]


def _jsonable(o):
    if isinstance(o, dict):
        return {str(k): _jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_jsonable(v) for v in o]
    if isinstance(o, (np.floating, float)):
        return None if not np.isfinite(o) else float(o)
    if isinstance(o, np.integer):
        return int(o)
    return o


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="blfquad-out/actuator-lag", help="output folder")
    ap.add_argument("--docs", action="store_true", help="copy the figures to docs/img/")
    ap.add_argument("--quick", action="store_true", help="coarse grids (a smoke run)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    res = run(out, args.quick)
    figs = plot(res, out)
    res["figures"] = {p.name: "plot() from analysis.json's flights and analysis" for p in figs}
    (out / "analysis.json").write_text(json.dumps(_jsonable(res), indent=1))
    if args.docs:
        img = ROOT / "docs" / "img"
        shutil.copy(figs[0], img / "actuator-lag-tau.png")
        shutil.copy(figs[1], img / "actuator-lag-delay.png")
    print(json.dumps(_jsonable(res["limits"]), indent=1))
    print(f"wrote {out / 'analysis.json'} and {', '.join(str(p) for p in figs)} in {res['wall_time_s']:.0f} s")


if __name__ == "__main__":
    sys.exit(main())
