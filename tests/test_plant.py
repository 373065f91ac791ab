"""Claims about the plant: eq. 1 (dynamics), eq. 2 (mixing), the RK4 integrator, Table 1 coefficients, and the
Section 4 disturbance and reference, checked on the compiled functions the engine calls."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from blfquad.plant.dynamics import N_STATE, derivative, rk4_step
from blfquad.plant.mixing import forces_to_inputs, inputs_to_forces, relative_rotor_speed, rotor_speeds
from blfquad.plant.native import advance_plant
from blfquad.plant.params import P_A1, P_K, P_MOTOR_TAU, Vehicle
from blfquad.scenarios.disturbance import disturbance, pack_disturbance
from blfquad.scenarios.reference import REF_SIZE, pack_reference, reference

G = 9.81
NO_DIST = pack_disturbance("none")


def fly(s0, u, omega, dt, n, p, dp=NO_DIST, t0=0.0):
    """n RK4 steps of eq. 1 with constant inputs; returns the final state."""
    s = np.array(s0, dtype=np.float64)
    work = np.empty((5, N_STATE))
    for k in range(n):
        rk4_step(t0 + k * dt, s, np.asarray(u, dtype=np.float64), omega, dt, p, dp, work)
    return s


def rhs(t, s, u, omega, p, dp=NO_DIST):
    out = np.empty(N_STATE)
    derivative(t, np.asarray(s, dtype=np.float64), np.asarray(u, dtype=np.float64), omega, p, dp, out)
    return out


def advance(x, f, f_cmd, n_sub, dt, p, dp=NO_DIST, t=0.0):
    """plant.native.advance_plant on copies; returns (state, rotor forces)."""
    x = np.array(x, dtype=np.float64)
    f = np.array(f, dtype=np.float64)
    work = np.empty((5, N_STATE))
    u = np.empty(4)
    advance_plant(t, x, f, np.asarray(f_cmd, dtype=np.float64), p, dp, (n_sub, dt), (work, u))
    return x, f


# ---- hover and free fall -------------------------------------------------------------------------------------
def test_hover_thrust_makes_every_acceleration_vanish_at_rest():
    veh = Vehicle()
    p = veh.pack()
    f = np.full(4, veh.hover_thrust_per_rotor)
    u = np.empty(4)
    forces_to_inputs(f, p, u)
    omega = relative_rotor_speed(f, p)
    s = np.zeros(N_STATE)
    s[:3] = [0.3, -1.0, 2.0]
    assert omega == 0.0
    np.testing.assert_allclose(u, [G, 0.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(rhs(0.0, s, u, omega, p), np.zeros(N_STATE), atol=1e-12)


def test_hover_at_hover_thrust_stays_put_for_ten_seconds():
    veh = Vehicle()
    p = veh.pack()
    x0 = np.zeros(N_STATE)
    x0[:3] = [0.0, 1.5, 2.0]
    f = np.full(4, veh.hover_thrust_per_rotor)
    x, f_after = advance(x0, f, f, n_sub=10_000, dt=1e-3, p=p)
    assert np.max(np.abs(x[:3] - x0[:3])) < 1e-9
    assert np.max(np.abs(x[3:])) < 1e-9
    np.testing.assert_array_equal(f_after, f)


def test_free_fall_without_drag_matches_minus_half_g_t_squared():
    p = Vehicle(trans_drag=0.0).pack()
    s0 = np.zeros(N_STATE)
    s0[2] = 10.0
    s0[6] = 0.4  # a constant sideways velocity, to check x(t) = x0 + v t too
    dt, n = 1e-3, 2000
    t = dt * n
    s = fly(s0, [0.0, 0.0, 0.0, 0.0], 0.0, dt, n, p)
    assert abs(s[2] - (10.0 - 0.5 * G * t * t)) < 1e-9
    assert abs(s[8] - (-G * t)) < 1e-9
    assert abs(s[0] - 0.4 * t) < 1e-9
    assert abs(s[1]) < 1e-12


def test_free_fall_with_drag_approaches_the_terminal_velocity_minus_g_over_a3():
    veh = Vehicle()
    a3 = veh.coefficients()[2]
    s = fly(np.zeros(N_STATE), [0.0] * 4, 0.0, 1e-2, 3000, veh.pack())  # 30 s, 6 time constants
    t = 30.0
    expected = -G / a3 * (1.0 - math.exp(-a3 * t))
    assert abs(s[8] - expected) < 1e-6


# ---- the integrator --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("dist", ["none", "paper"])
def test_rk4_global_error_shrinks_sixteenfold_when_the_step_halves(dist):
    """Fourth order: constant thrust and torques, drag, gyroscopic term, and (for "paper") a time-varying
    disturbance, which would drop the order if the RK4 stages were evaluated at the wrong times."""
    p = Vehicle().pack()
    dp = pack_disturbance(dist, scale=20.0)
    u = np.array([1.1 * G, 0.6, -0.4, 0.3])
    omega = 150.0
    s0 = np.zeros(N_STATE)
    s0[6:9] = [0.5, -0.3, 0.2]
    s0[9:12] = [0.2, -0.1, 0.3]
    T = 2.0
    oracle = solve_ivp(
        lambda t, s: rhs(t, s, u, omega, p, dp), (0.0, T), s0, method="DOP853", rtol=1e-13, atol=1e-14
    ).y[:, -1]
    e_coarse = np.max(np.abs(fly(s0, u, omega, T / 50, 50, p, dp) - oracle))
    e_fine = np.max(np.abs(fly(s0, u, omega, T / 100, 100, p, dp) - oracle))
    assert e_fine > 1e-10  # well above the oracle's own error, so the ratio means something
    assert 12.0 <= e_coarse / e_fine <= 20.0


# ---- eq. 2 mixing ----------------------------------------------------------------------------------------------
def test_mixing_matches_printed_eq2_for_a_hand_computed_case():
    veh = Vehicle()  # m = 1.2, l = 0.2, J = (0.01, 0.01, 0.015), tau = b/k
    p = veh.pack()
    u = np.empty(4)
    forces_to_inputs(np.array([1.0, 2.0, 4.0, 8.0]), p, u)
    tau = 1.14e-7 / 2.98e-6
    np.testing.assert_allclose(
        u,
        [
            15.0 / 1.2,  # (1 + 2 + 4 + 8) / m
            0.2 * (1 + 2 - 4 - 8) / 0.01,  # -180
            0.2 * (1 - 2 - 4 + 8) / 0.01,  # 60
            tau * (1 - 2 + 4 - 8) / 0.015,
        ],
        rtol=1e-13,
    )
    assert u[1] == pytest.approx(-180.0) and u[2] == pytest.approx(60.0)


def test_mixing_round_trips_forces_to_inputs_to_forces():
    rng = np.random.default_rng(1)
    p = Vehicle(mass=1.4, arm_length=0.17, jxx=0.012, jyy=0.009, jzz=0.02).pack()
    u = np.empty(4)
    back = np.empty(4)
    for _ in range(50):
        f = rng.uniform(0.0, 6.0, 4)
        forces_to_inputs(f, p, u)
        inputs_to_forces(u, p, back)
        np.testing.assert_allclose(back, f, rtol=1e-12, atol=1e-12)


def test_mixing_round_trips_inputs_to_forces_to_inputs():
    rng = np.random.default_rng(2)
    p = Vehicle().pack()
    f = np.empty(4)
    back = np.empty(4)
    for _ in range(50):
        u = np.array([rng.uniform(0, 20), *rng.uniform(-50, 50, 3)])
        inputs_to_forces(u, p, f)
        forces_to_inputs(f, p, back)
        np.testing.assert_allclose(back, u, rtol=1e-12, atol=1e-10)


def test_rotor_speed_term_is_omega1_minus_omega2_plus_omega3_minus_omega4():
    p = Vehicle().pack()
    k = p[P_K]
    f = np.array([1.0, 2.0, 3.5, 0.5])
    w = np.sqrt(f / k)
    assert relative_rotor_speed(f, p) == pytest.approx(w[0] - w[1] + w[2] - w[3], rel=1e-14)
    speeds = np.empty(4)
    rotor_speeds(f, p, speeds)
    np.testing.assert_allclose(speeds, w, rtol=1e-14)
    same = np.full(4, 2.943)
    assert relative_rotor_speed(same, p) == 0.0


def test_advance_plant_feeds_the_rotor_speed_term_into_the_gyroscopic_coupling():
    """Unequal rotor speeds with a pitch rate must couple into roll through a_5 theta_dot Omega."""
    veh = Vehicle()
    p = veh.pack()
    f = np.array([2.0, 3.9, 2.0, 3.9])  # U_2 = U_3 = 0, U_4 != 0, Omega != 0
    x0 = np.zeros(N_STATE)
    x0[10] = 1.0  # theta_dot
    x, _ = advance(x0, f, f, n_sub=10, dt=1e-3, p=p)
    u = np.empty(4)
    forces_to_inputs(f, p, u)
    omega = relative_rotor_speed(f, p)
    assert omega < -100.0
    np.testing.assert_allclose(x, fly(x0, u, omega, 1e-3, 10, p), rtol=0, atol=1e-15)
    a5 = veh.coefficients()[4]
    assert x[9] == pytest.approx(a5 * 1.0 * omega * 0.01, rel=0.05)  # phi_dot ~ a_5 theta_dot Omega t
    assert abs(fly(x0, u, 0.0, 1e-3, 10, p)[9]) < 0.05 * abs(x[9])  # and it is the Omega term that does it


def test_motor_lag_moves_rotor_forces_exponentially_toward_the_command():
    tau = 0.02
    p = Vehicle(motor_tau_s=tau).pack()
    assert p[P_MOTOR_TAU] == tau
    f0 = np.full(4, 2.0)
    f_cmd = np.array([3.0, 1.0, 2.5, 2.0])
    n, dt = 30, 1e-3
    _, f = advance(np.zeros(N_STATE), f0, f_cmd, n_sub=n, dt=dt, p=p)
    np.testing.assert_allclose(f, f_cmd + (f0 - f_cmd) * math.exp(-n * dt / tau), rtol=1e-12)


# ---- eq. 1 signs -----------------------------------------------------------------------------------------------
def test_positive_roll_input_raises_phi_then_thrust_pushes_toward_minus_y():
    p = Vehicle().pack()
    u = np.array([G, 2.0, 0.0, 0.0])
    d = rhs(0.0, np.zeros(N_STATE), u, 0.0, p)
    assert d[9] == pytest.approx(2.0, abs=1e-15)  # phi-ddot = U_2 at rest
    s = fly(np.zeros(N_STATE), u, 0.0, 1e-3, 500, p)
    assert s[3] > 0.2  # phi ~ U_2 t^2 / 2 = 0.25
    assert s[7] < -0.1 and s[1] < -0.01  # y-ddot = -sin(phi) U_1 with psi = 0
    assert abs(s[0]) < 1e-12 and abs(s[4]) < 1e-12 and abs(s[5]) < 1e-12


def test_positive_pitch_input_accelerates_toward_plus_x():
    p = Vehicle().pack()
    s = fly(np.zeros(N_STATE), [G, 0.0, 2.0, 0.0], 0.0, 1e-3, 500, p)
    assert s[4] > 0.2 and s[6] > 0.1  # x-ddot = c_phi s_theta c_psi U_1
    assert abs(s[1]) < 1e-12


# ---- coefficients a_1 .. a_11 ----------------------------------------------------------------------------------
def test_coefficients_follow_the_documented_formulas():
    v = Vehicle(mass=1.5, jxx=0.011, jyy=0.013, jzz=0.021, rotor_inertia=4e-5, trans_drag=0.3, rot_drag=2e-3)
    jx, jy, jz, jr = 0.011, 0.013, 0.021, 4e-5
    expected = [
        0.3 / 1.5, 0.3 / 1.5, 0.3 / 1.5,
        (jy - jz) / jx, jr / jx, 2e-3 / jx,
        (jz - jx) / jy, -jr / jy, 2e-3 / jy,
        (jx - jy) / jz, 2e-3 / jz,
    ]  # fmt: skip
    np.testing.assert_allclose(v.coefficients(), expected, rtol=1e-14)
    np.testing.assert_allclose(v.pack()[P_A1 : P_A1 + 11], expected, rtol=1e-14)


def test_default_coefficients_have_the_documented_values():
    a = Vehicle().coefficients()
    assert a[0] == pytest.approx(0.208, abs=1e-3)
    assert a[5] == pytest.approx(0.1) and a[8] == pytest.approx(0.1)
    assert a[10] == pytest.approx(0.067, abs=1e-3)
    assert a[3] == pytest.approx(-0.5) and a[6] == pytest.approx(0.5) and a[9] == pytest.approx(0.0)


# ---- Section 4 disturbance -------------------------------------------------------------------------------------
def section4_disturbance(t):
    return np.array([
        0.1 * math.cos(t), 0.1 * math.sin(t), 0.1 * math.sin(t) * math.cos(t),
        0.02 * math.sin(0.5 * t), 0.02 * math.cos(0.5 * t), 0.02 * math.sin(0.5 * t) * math.cos(0.5 * t),
    ])  # fmt: skip


@pytest.mark.parametrize("t", [0.0, 0.7, 3.1, 17.25])
def test_paper_disturbance_equals_section4_formulas(t):
    np.testing.assert_allclose(disturbance(t, pack_disturbance("paper")), section4_disturbance(t), atol=1e-15)


def test_disturbance_scale_multiplies_the_paper_disturbance():
    for t in (0.4, 2.2):
        np.testing.assert_allclose(
            disturbance(t, pack_disturbance("paper", scale=2.5)), 2.5 * section4_disturbance(t), atol=1e-15
        )


def test_disturbance_none_is_zero():
    assert disturbance(1.3, pack_disturbance("none")) == (0.0,) * 6


def test_disturbances_enter_eq1_as_accelerations_on_the_matching_axes():
    veh = Vehicle()
    p = veh.pack()
    t = 1.1
    d = rhs(t, np.zeros(N_STATE), [G, 0.0, 0.0, 0.0], 0.0, p, pack_disturbance("paper"))
    np.testing.assert_allclose(d[6:], section4_disturbance(t), atol=1e-12)


# ---- Section 4 reference ---------------------------------------------------------------------------------------
def ref_at(t, rp):
    out = np.empty(REF_SIZE)
    reference(t, rp, out)
    return out


@pytest.mark.parametrize("t", [0.0, 4.0, 11.3, 29.0])
def test_paper_helix_equals_section4_formulas(t):
    r = ref_at(t, pack_reference())  # defaults are Section 4's values
    w = 2.0 * math.pi / 30.0
    assert r[0] == pytest.approx(-1.5 * math.sin(w * t), abs=1e-14)
    assert r[1] == pytest.approx(1.5 * math.cos(w * t), abs=1e-14)
    assert r[2] == pytest.approx(1.5 * math.cos(w * t) ** 2 + 0.5, abs=1e-14)
    assert r[9] == pytest.approx(math.sin(w * t), abs=1e-14)


@pytest.mark.parametrize("kind", ["paper-helix", "circle", "figure-eight"])
def test_reference_velocity_and_acceleration_match_finite_differences(kind):
    rp = pack_reference(kind, period_s=20.0, radius_m=1.2, center_m=(0.3, -0.4))
    h = 1e-4
    for t in (0.5, 3.7, 12.9):
        rm, r0, rpl = ref_at(t - h, rp), ref_at(t, rp), ref_at(t + h, rp)
        pos = [0, 1, 2, 9]
        vel = [3, 4, 5, 10]
        acc = [6, 7, 8, 11]
        np.testing.assert_allclose(r0[vel], (rpl[pos] - rm[pos]) / (2 * h), atol=1e-7)
        np.testing.assert_allclose(r0[acc], (rpl[vel] - rm[vel]) / (2 * h), atol=1e-7)
        np.testing.assert_allclose(r0[acc], (rpl[pos] - 2 * r0[pos] + rm[pos]) / h**2, atol=2e-5)


def test_hover_reference_is_the_fixed_point_with_zero_derivatives():
    r = ref_at(7.0, pack_reference("hover", center_m=(0.3, -0.2), altitude_m=1.1))
    np.testing.assert_array_equal(r, [0.3, -0.2, 1.1] + [0.0] * 9)
