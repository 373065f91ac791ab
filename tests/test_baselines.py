"""The comparison controllers of Section 4 (cascaded PID and the fuzzy self-tuning FLS-PID) on the paper preset:
they fly, the fuzzy gains really vary, and their constraint monitor runs the paper's boundary on their own errors.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import blfquad
from blfquad.control import common as cm
from blfquad.control.boundary import BP_SIZE, boundary_init, boundary_step
from blfquad.control.fuzzy import fuzzy_gains
from blfquad.simulation.build import pack
from blfquad.simulation.runner import resolve

AXES = ("x", "y", "z", "phi", "theta", "psi")
ZERO_SCALES = [f"controller.{k}_scale=[0,0,0,0,0,0]" for k in ("kp", "ki", "kd")]
NO_QUANTIZER = ["quantizer.enabled=false"]


@pytest.fixture(scope="module")
def paper_flights() -> dict:
    return {c: blfquad.simulate("paper", c) for c in ("pid", "fls-pid")}


@pytest.fixture(scope="module")
def unquantized_flights() -> dict:
    return {c: blfquad.simulate("paper", c, sets=NO_QUANTIZER) for c in ("pid", "fls-pid")}


# ---- they fly the paper's experiment ----------------------------------------------------------------------
@pytest.mark.parametrize("ctrl", ["pid", "fls-pid"])
def test_baseline_flies_the_60s_paper_preset_with_position_errors_below_20cm(paper_flights, ctrl):
    res = paper_flights[ctrl]
    assert res.status == "ok", (res.status, res.status_detail)
    assert res.samples == 60_000
    for axis in AXES:
        m = res.metrics[axis]
        assert math.isfinite(m["mvte"]) and math.isfinite(m["rmsvte"])
        assert 0.0 <= m["rmsvte"] <= m["mvte"]
    for axis in ("x", "y", "z"):
        assert res.metrics[axis]["mvte"] < 0.2, (axis, res.metrics[axis])
    assert res.constraints["violations"] == 0


# ---- the fuzzy gains vary ---------------------------------------------------------------------------------
def replay_x_axis(res, gains, fuzzy: bool) -> np.ndarray:
    """u_1 of the x position loop recomputed from the logged state and reference (control/pid.py's law):
    u = a_d + Kp e + Kd e' + Ki int(e), with K = K0 + K_scale dK(e, e') when ``fuzzy``."""
    dt = 1e-3
    e = res.column("x_ref") - res.column("x")
    ed = res.column("vx_ref") - res.column("vx")
    ff = res.column("ax_ref")
    dk = np.empty(3)
    out = np.empty(len(e))
    integ = 0.0
    for k in range(len(e)):
        integ = min(max(integ + e[k] * dt, -gains.i_limit), gains.i_limit)
        kp, ki, kd = gains.kp[0], gains.ki[0], gains.kd[0]
        if fuzzy:
            fuzzy_gains(e[k] * gains.e_scale[0], ed[k] * gains.ec_scale[0], dk)
            kp = max(kp + gains.kp_scale[0] * dk[0], 0.0)
            ki = max(ki + gains.ki_scale[0] * dk[1], 0.0)
            kd = max(kd + gains.kd_scale[0] * dk[2], 0.0)
        out[k] = ff[k] + kp * e[k] + kd * ed[k] + ki * integ
    return out


def test_fls_pid_and_pid_share_base_gains_but_fly_differently_without_the_quantizer(unquantized_flights):
    pid, fls = unquantized_flights["pid"], unquantized_flights["fls-pid"]
    _, g_pid = resolve("paper", "pid", NO_QUANTIZER)
    _, g_fls = resolve("paper", "fls-pid", NO_QUANTIZER)
    assert (g_fls.kp, g_fls.ki, g_fls.kd, g_fls.i_limit) == (g_pid.kp, g_pid.ki, g_pid.kd, g_pid.i_limit)
    assert pid.status == fls.status == "ok"
    assert pid.metrics != fls.metrics
    assert any(pid.metrics[a]["rmsvte"] != fls.metrics[a]["rmsvte"] for a in AXES)
    assert not np.array_equal(pid.log, fls.log)


def test_fls_pid_x_command_is_pid_with_fuzzy_corrected_gains(unquantized_flights):
    """Replaying the x loop from the log: fls-pid's u_1 is the self-tuned law, not the fixed-gain one."""
    fls = unquantized_flights["fls-pid"]
    _, g = resolve("paper", "fls-pid", NO_QUANTIZER)
    u = fls.column("u1")
    np.testing.assert_allclose(replay_x_axis(fls, g, fuzzy=True), u, rtol=1e-12, atol=1e-12)
    fixed = replay_x_axis(fls, g, fuzzy=False)
    assert np.max(np.abs(fixed - u)) > 1e-3  # the corrections K_scale dK are not negligible
    # and plain pid's u_1 is the fixed-gain law on its own flight
    pid = unquantized_flights["pid"]
    np.testing.assert_allclose(replay_x_axis(pid, g, fuzzy=False), pid.column("u1"), rtol=1e-12, atol=1e-12)


def test_fls_pid_with_zero_fuzzy_scales_is_bit_identical_to_pid(paper_flights):
    fls0 = blfquad.simulate("paper", "fls-pid", sets=ZERO_SCALES)
    pid = paper_flights["pid"]
    assert np.array_equal(fls0.log, pid.log)
    assert np.array_equal(fls0.summary, pid.summary)
    assert fls0.transmissions == pid.transmissions
    assert not np.array_equal(paper_flights["fls-pid"].log, pid.log)  # with the default scales it is not


# ---- the constraint monitor -------------------------------------------------------------------------------
def replay_boundary(res, cp: np.ndarray, axis: int, t_end: float) -> np.ndarray:
    """Phi_{i,1} of eqs. 7-8 run afresh on the flight's own logged |e_{i,1}|, up to t_end."""
    bp = cp[cm.H_BND1 : cm.H_BND1 + BP_SIZE].copy()
    sc = cp[cm.H_BSCALE1 + axis]
    bs = boundary_init(bp)
    t = res.column("t")
    z = res.column(f"z1_{AXES[axis]}")
    n = int(np.searchsorted(t, t_end))
    return np.array([sc * boundary_step(float(t[k]), abs(float(z[k])) / sc, bp, bs)[0] for k in range(n)])


@pytest.mark.parametrize("ctrl", ["pid", "fls-pid"])
def test_baseline_monitor_boundary_starts_at_mu0_plus_mue_and_is_constant_after_Tc(paper_flights, ctrl):
    res = paper_flights[ctrl]
    cfg, _ = resolve("paper", ctrl)
    b = cfg.boundary
    t = res.column("t")
    for axis in AXES:
        phi1 = res.column(f"Phi1_{axis}")
        assert b.mu0 + b.mue == 1.5  # Table 2
        assert phi1[0] == pytest.approx(b.mu0 + b.mue, abs=1e-15)
        late = phi1[t >= b.tc_s]
        assert np.all(late == late[0])
        # Remark 3: after T_c Phi = mu_e(m), and eq. 8 shrinks mu_e by l_mue per adjustment
        m = math.log(late[0] / b.mue) / math.log(b.l_mue)
        assert m == pytest.approx(round(m), abs=1e-9) and round(m) >= 1
        assert np.all(phi1 > 0.0)
        assert np.all(res.column(f"Phi2_{axis}") == np.inf)  # no velocity barrier for a baseline
        assert np.all(res.column(f"z2_{axis}") == 0.0)


@pytest.mark.parametrize("ctrl", ["pid", "fls-pid"])
def test_baseline_monitor_is_the_boundary_run_on_the_baselines_own_errors(paper_flights, ctrl):
    res = paper_flights[ctrl]
    cfg, gains = resolve("paper", ctrl)
    cp = pack(cfg, ctrl, gains).cp
    n = int(np.searchsorted(res.column("t"), cfg.boundary.tc_s + 0.5))
    for axis in range(6):
        name = AXES[axis]
        np.testing.assert_array_equal(
            replay_boundary(res, cp, axis, cfg.boundary.tc_s + 0.5), res.column(f"Phi1_{name}")[:n]
        )
    # the logged e_{i,1} are the baseline's errors (position against the reference)
    np.testing.assert_array_equal(res.column("z1_x"), res.column("x") - res.column("x_ref"))


def test_baseline_monitor_boundary_reacts_to_the_baselines_errors():
    """Started 1.45 m off the reference, pid's monitor boundary shrinks more slowly than on the nominal flight
    (eq. 8 triggers on l |z| < Phi), and still equals the boundary replayed on that flight's errors."""
    sets = ["duration_s=5"]
    nominal = blfquad.simulate("paper", "pid", sets=sets)
    offset = blfquad.simulate("paper", "pid", sets=[*sets, "initial.position=[1.45,1.5,2.0]"])
    cfg, gains = resolve("paper", "pid", sets)
    cp = pack(cfg, "pid", gains).cp
    assert offset.column("z1_x")[0] == pytest.approx(1.45)
    t = nominal.column("t")
    late_start = (t > 0.05) & (t < 1.5)
    assert np.all(offset.column("Phi1_x")[late_start] > nominal.column("Phi1_x")[late_start])
    np.testing.assert_array_equal(replay_boundary(offset, cp, 0, 5.0), offset.column("Phi1_x"))
