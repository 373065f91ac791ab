"""The flight stack's estimator (issue 22; plant/estimation.py, plant/sensing.py ``measure_kalman``).

* the compiled filter against filterpy's ``KalmanFilter`` as the oracle, to 1e-9, on a measurement sequence logged
  from a flight: the filter at the fusion horizon (predictions and updates), and the estimate given to the
  controller against an offline re-run with every mocap sample at the instant it measured, propagated to now;
* its consistency: NEES and NIS inside their chi-square bounds over a Monte Carlo (and outside them when the
  filter's noise is wrong: the test can fail);
* ``difference`` unchanged, a kalman flight bit-reproducible, the bad input refused.
"""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter
from scipy.stats import chi2

import blfquad
from blfquad.plant import estimation as es
from blfquad.plant import sensing as sn
from blfquad.plant.attitude import rotation_zyx
from blfquad.plant.params import P_SENS
from blfquad.scenarios.loader import ConfigError, build_config
from blfquad.simulation import build
from blfquad.simulation import engine as en

KALMAN = ['sensor.kind="mocap"', 'sensor.estimator="kalman"']


def transition(r: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """F and B of the filter's model (the textbook form, written here independently of the compiled code)."""
    f = np.eye(9)
    f[0:3, 3:6] = h * np.eye(3)
    f[0:3, 6:9] = -0.5 * h * h * r
    f[3:6, 6:9] = -h * r
    b = np.zeros((9, 3))
    b[0:3] = 0.5 * h * h * np.eye(3)
    b[3:6] = h * np.eye(3)
    return f, b


def process_noise(h: float, q_acc: float, q_bias: float) -> np.ndarray:
    q = np.zeros((9, 9))
    for j in range(3):
        q[j, j] = 0.25 * h**4 * q_acc
        q[j, 3 + j] = q[3 + j, j] = 0.5 * h**3 * q_acc
        q[3 + j, 3 + j] = h * h * q_acc
        q[6 + j, 6 + j] = q_bias
    return q


def logged_sequence(seconds: float = 3.0, sets: tuple[str, ...] = ()) -> dict:
    """Fly se3 on flight-stack for ``seconds``, then run the compiled sensor over the logged true states step by
    step, recording what the filter was given (the rotated accelerometer and its rotation, each mocap sample) and
    what it held (the horizon's mean, covariance and sample, the estimate)."""
    cfg = build_config("flight-stack", [f"duration_s={seconds}", *sets])
    res = blfquad.simulate(cfg, controller="se3")
    xs = res.log[:, en.L_X : en.L_X + 12]
    pp = build.plant_vector(cfg)
    sp = pp[P_SENS : P_SENS + sn.SP_SIZE].copy()
    aux = build.initial_aux(cfg)
    h = cfg.control_dt_s
    lat = build.latency_steps(cfg)
    kf = sn.AUX_RING + 3 * (lat + 1)
    ring = kf + es.KF_RING
    sn.seed_sensor(sp)
    meas = np.empty(12)
    rec: dict[str, list] = {"aw": [], "r": [], "z": [], "xh": [], "ph": [], "hk": [], "xo": [], "meas": []}
    for k in range(xs.shape[0]):
        t = k * h
        sn.measure(k, t, h, xs[k], meas, sp, aux)
        s = ring + es.SL_SIZE * (k % (lat + 1))
        rec["aw"].append(aux[s + es.SL_AW : s + es.SL_AW + 3].copy())
        rec["r"].append(aux[s + es.SL_R : s + es.SL_R + 9].reshape(3, 3).copy())
        fused = aux[sn.AUX_PREV_T] == t
        rec["z"].append(aux[sn.AUX_POS : sn.AUX_POS + 3].copy() if fused else None)
        rec["xh"].append(aux[kf + es.KF_XH : kf + es.KF_XH + 9].copy())
        rec["ph"].append(aux[kf + es.KF_PH : kf + es.KF_PH + 81].reshape(9, 9).copy())
        rec["hk"].append(int(aux[kf + es.KF_HK]))
        rec["xo"].append(aux[kf + es.KF_XO : kf + es.KF_XO + 9].copy())
        rec["meas"].append(meas.copy())
    ep = sp[sn.SP_EST : sn.SP_EST + es.EP_SIZE]
    rec.update(h=h, lat=lat, ep=ep.copy(), x0=xs[0].copy(), truth=xs, log_est=res.log[:, en.L_EST : en.L_EST + 12])
    return rec


@pytest.fixture(scope="module")
def seq() -> dict:
    return logged_sequence()


def oracle(seq: dict) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """filterpy's filter over the logged sequence, every mocap sample fused at the instant it measured
    (arrival k measures sample max(k - lat, 0)): the posterior mean and covariance at every sample."""
    h, lat, ep = seq["h"], seq["lat"], seq["ep"]
    g = ep[es.EP_G]
    kf = KalmanFilter(dim_x=9, dim_z=3)
    kf.x = np.concatenate([seq["x0"][0:3], seq["x0"][6:9], np.zeros(3)])
    kf.P = np.diag([ep[es.EP_P0_POS]] * 3 + [ep[es.EP_P0_VEL]] * 3 + [ep[es.EP_P0_BIAS]] * 3)
    kf.H = np.hstack([np.eye(3), np.zeros((3, 6))])
    kf.R = np.eye(3) * ep[es.EP_R_POS]
    q = process_noise(h, ep[es.EP_Q_ACC], ep[es.EP_Q_BIAS])
    by_instant: dict[int, list[np.ndarray]] = {}
    for k, z in enumerate(seq["z"]):
        if z is not None:
            by_instant.setdefault(max(k - lat, 0), []).append(z)
    xs, ps = [], []
    n = len(seq["z"])
    for i in range(n):
        if i > 0:
            f, b = transition(seq["r"][i], h)
            kf.predict(u=seq["aw"][i] - np.array([0.0, 0.0, g]), B=b, F=f, Q=q)
        for z in by_instant.get(i, []):
            kf.update(z)
        xs.append(kf.x.copy())
        ps.append(kf.P.copy())
    return xs, ps


def test_the_compiled_filter_at_its_horizon_is_filterpys_kalman_filter(seq):
    xs, ps = oracle(seq)
    lat = seq["lat"]
    checked = 0
    for k in range(lat, len(seq["z"])):
        i = seq["hk"][k]
        assert i == k - lat
        np.testing.assert_allclose(seq["xh"][k], xs[i], rtol=0, atol=1e-9)
        np.testing.assert_allclose(seq["ph"][k], ps[i], rtol=1e-9, atol=1e-15)
        checked += 1
    fused = sum(z is not None for z in seq["z"])
    assert checked > 2900 and fused >= 350  # 3 s at 1 kHz; 120 Hz mocap


def test_the_delayed_fusion_is_an_offline_rerun_propagated_to_now(seq):
    """The estimate at sample k: filterpy's posterior at the instant of the newest sample (k - lat), its mean
    propagated with the accelerometer samples k - lat + 1 .. k."""
    xs, _ = oracle(seq)
    h, lat, g = seq["h"], seq["lat"], seq["ep"][es.EP_G]
    gvec = np.array([0.0, 0.0, g])
    worst = 0.0
    for k in range(lat, len(seq["z"])):
        x = xs[k - lat].copy()
        for i in range(k - lat + 1, k + 1):
            f, b = transition(seq["r"][i], h)
            x = f @ x + b @ (seq["aw"][i] - gvec)
        worst = max(worst, float(np.abs(seq["xo"][k] - x).max()))
        np.testing.assert_allclose(seq["xo"][k], x, rtol=0, atol=1e-9)
        np.testing.assert_array_equal(seq["meas"][k][0:3], seq["xo"][k][0:3])
        np.testing.assert_array_equal(seq["meas"][k][6:9], seq["xo"][k][3:6])
    assert worst < 1e-9


def test_the_logged_estimate_is_what_the_controller_was_given(seq):
    """The flight's log (``x_est`` .. ``psi_dot_est``) holds the sensor's output, sample for sample."""
    np.testing.assert_array_equal(np.array(seq["meas"]), seq["log_est"])


def test_a_wrong_filter_is_caught_by_the_oracle():
    """The oracle comparison can fail: a filter whose process noise differs from filterpy's is off by more than
    1e-9."""
    seq = logged_sequence(0.5)
    xs, _ = oracle(seq)
    seq["ep"] = seq["ep"].copy()
    seq["ep"][es.EP_Q_ACC] *= 1.01
    ys, _ = oracle(seq)
    assert max(float(np.abs(a - b).max()) for a, b in zip(xs, ys, strict=True)) > 1e-9


# ---- consistency: NEES and NIS over a Monte Carlo ----------------------------------------------------------------
def monte_carlo(runs: int, q_scale: float = 1.0, steps: int = 800, every: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """The compiled predict and update on the filter's own model (a linear-Gaussian truth: a turning vehicle
    with the accelerometer's bias a random walk, position measured every ``every`` steps); the filter's
    accelerometer noise variance ``q_scale`` times the truth's. Returns the ensemble-mean NEES at every update
    (runs x 9 degrees of freedom) and NIS (runs x 3)."""
    h, sigma_a, walk, r_pos, g = 0.001, 0.05, 1e-4 * np.sqrt(0.001), 0.0005**2, 9.81
    q = (h, g, sigma_a**2 * q_scale, walk**2)
    nees = np.zeros(steps // every)
    nis = np.zeros(steps // every)
    for run in range(runs):
        rng = np.random.default_rng(1000 + run)
        p0 = np.array([0.0005**2] * 3 + [0.01**2] * 3 + [0.05**2] * 3)
        truth = rng.normal(0.0, np.sqrt(p0))  # the state drawn from the filter's prior around 0
        x = np.zeros(9)
        p = np.diag(p0).ravel().copy()
        ring = np.zeros(es.SL_SIZE)
        scr = np.zeros(es.NX * es.NX)
        z = np.zeros(3)
        m = 0
        for k in range(1, steps + 1):
            t = k * h
            r = np.zeros((3, 3))
            rotation_zyx(0.1 * np.sin(t), 0.1 * np.cos(2 * t), 0.5 * t, r)
            rot = r.ravel()
            f_true = np.array([0.3 * np.sin(3 * t), -0.2, g])  # specific force, body frame
            acc = r @ f_true - np.array([0.0, 0.0, g])
            truth[0:3] += h * truth[3:6] + 0.5 * h * h * acc
            truth[3:6] += h * acc
            f_meas = f_true + truth[6:9] + sigma_a * rng.standard_normal(3)  # the bias of the interval's start
            truth[6:9] += walk * rng.standard_normal(3)
            ring[es.SL_AW : es.SL_AW + 3] = r @ f_meas
            ring[es.SL_R : es.SL_R + 9] = rot
            es.predict(x, 0, p, 0, ring, 0, q, scr, 0)
            if k % every == 0:
                z[:] = truth[0:3] + np.sqrt(r_pos) * rng.standard_normal(3)
                pm = p.reshape(9, 9)
                s = pm[0:3, 0:3] + r_pos * np.eye(3)
                nu = z - x[0:3]
                nis[m] += nu @ np.linalg.solve(s, nu)
                es.update(x, 0, p, 0, z, 0, r_pos, scr, 0)
                e = truth - x
                nees[m] += e @ np.linalg.solve(p.reshape(9, 9), e)
                m += 1
    return nees / runs, nis / runs


def inside(mean: np.ndarray, runs: int, dof: int) -> float:
    """The share of the ensemble means inside the two-sided 99 % chi-square interval of runs x dof."""
    lo, hi = chi2.ppf(0.005, runs * dof) / runs, chi2.ppf(0.995, runs * dof) / runs
    return float(np.mean((mean >= lo) & (mean <= hi)))


def test_nees_and_nis_are_inside_their_chi_square_bounds_over_a_monte_carlo():
    runs = 100
    nees, nis = monte_carlo(runs)
    assert inside(nees, runs, 9) >= 0.95, (nees.mean(), inside(nees, runs, 9))
    assert inside(nis, runs, 3) >= 0.95, (nis.mean(), inside(nis, runs, 3))
    assert 8.0 < nees.mean() < 10.0 and 2.6 < nis.mean() < 3.4


def test_an_overconfident_filter_fails_the_same_bounds():
    runs = 40
    nees, _ = monte_carlo(runs, q_scale=0.01)
    assert inside(nees, runs, 9) < 0.5


# ---- the option: difference unchanged, kalman reproducible, bad input ----------------------------------------------
def test_difference_is_todays_sensor_bit_for_bit():
    a = blfquad.simulate("hardware-like", controller="pid", sets=["duration_s=2"])
    b = blfquad.simulate("hardware-like", controller="pid", sets=["duration_s=2", 'sensor.estimator="difference"'])
    np.testing.assert_array_equal(a.log, b.log)
    np.testing.assert_array_equal(a.summary, b.summary)
    assert build.initial_aux(build_config("hardware-like")).size == sn.aux_size(10)  # no estimator state
    assert build.plant_vector(build_config("hardware-like"))[P_SENS + sn.SP_EST :].max() == 0.0


def test_flight_stack_with_the_difference_estimator_is_hardware_like_bit_for_bit():
    """flight-stack is hardware-like's vehicle and motion capture: only the estimator differs (docs/sensing.md)."""
    a = blfquad.simulate("hardware-like", controller="se3", sets=["duration_s=2"])
    b = blfquad.simulate("flight-stack", controller="se3", sets=["duration_s=2", 'sensor.estimator="difference"'])
    np.testing.assert_array_equal(a.log, b.log)
    np.testing.assert_array_equal(a.summary, b.summary)


def test_a_kalman_flight_is_bit_reproducible_and_its_seed_matters():
    a = blfquad.simulate("flight-stack", controller="pid", sets=["duration_s=2"])
    b = blfquad.simulate("flight-stack", controller="pid", sets=["duration_s=2"])
    c = blfquad.simulate("flight-stack", controller="pid", sets=["duration_s=2"], seed=5)
    np.testing.assert_array_equal(a.log, b.log)
    assert not np.array_equal(a.log[:, en.L_EST :], c.log[:, en.L_EST :])
    est = a.estimation
    assert set(est) >= {"x", "vx", "phi", "psi_dot"} and 0.0 < est["vx"] < 0.01


@pytest.mark.parametrize(
    "key", ["accel_noise_density", "accel_bias_walk", "accel_bias_m_s2", "gyro_noise_density", "gyro_bias_walk",
            "gyro_bias_rad_s", "kalman_accel_noise_density", "kalman_position_noise_m"],
)  # fmt: skip
@pytest.mark.parametrize("value", ["-1e-3", "nan"])
def test_a_negative_or_nan_density_is_refused_naming_the_key(key, value):
    with pytest.raises(ConfigError, match=rf"sensor\.{key}"):
        build_config("flight-stack", [f"sensor.{key}={value}"])


@pytest.mark.parametrize(
    ("key", "scale"),
    [("accel_noise_density", 175e-6 * 9.80665), ("gyro_noise_density", 0.014 * np.pi / 180),
     ("accel_bias_m_s2", 20e-3 * 9.80665), ("gyro_bias_rad_s", np.pi / 180)],
)  # fmt: skip
def test_an_absurd_density_is_refused_naming_the_key(key, scale):
    build_config("flight-stack", [f"sensor.{key}={999 * scale}"])  # just inside
    with pytest.raises(ConfigError, match=rf"sensor\.{key} = .* over 1000 times the BMI088"):
        build_config("flight-stack", [f"sensor.{key}={1001 * scale}"])


def test_an_estimator_with_the_ideal_sensor_is_refused_by_the_effect_rule():
    with pytest.raises(ConfigError, match=r"^sensor.estimator: has no effect with sensor.kind = 'ideal'"):
        build_config("paper", ['sensor.estimator="kalman"'])
    with pytest.raises(ConfigError, match=r"^sensor.gyro_cutoff_hz: has no effect with sensor.estimator"):
        build_config("mocap", ["sensor.gyro_cutoff_hz=40"])
    with pytest.raises(ConfigError, match=r"^sensor.velocity_cutoff_hz: has no effect with sensor.estimator"):
        build_config("flight-stack", ["sensor.velocity_cutoff_hz=30"])
    assert build_config("paper", KALMAN).sensor.estimator == "kalman"
