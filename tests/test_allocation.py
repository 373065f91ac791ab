"""Rotor allocation within the limits (control/allocation.py): every rotor command inside [f_min, f_max], the
inputs unchanged when they are feasible, and the priorities (thrust, then roll and pitch, then yaw)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from blfquad.control.allocation import allocate
from blfquad.plant.mixing import inputs_to_forces
from blfquad.plant.params import P_FMAX, P_FMIN, Vehicle


def _vehicle() -> np.ndarray:
    return Vehicle().pack()


@settings(max_examples=400, deadline=None)
@given(
    u1=st.floats(-20.0, 60.0),
    u2=st.floats(-400.0, 400.0),
    u3=st.floats(-400.0, 400.0),
    u4=st.floats(-100.0, 100.0),
)
def test_every_rotor_command_is_within_the_limits_and_feasible_inputs_pass_unchanged(u1, u2, u3, u4):
    p = _vehicle()
    f = np.empty(4)
    n = allocate(u1, u2, u3, u4, p, 0, f, 0)
    assert np.all(f >= p[P_FMIN]) and np.all(f <= p[P_FMAX])
    # the forces are those of the allocated inputs (to rounding), so U' is what the rotors deliver
    g = np.empty(4)
    inputs_to_forces(np.array(n), p, g)
    assert np.allclose(f, g, rtol=0.0, atol=1e-9)
    raw = np.empty(4)
    inputs_to_forces(np.array([u1, u2, u3, u4]), p, raw)
    if np.all(raw >= p[P_FMIN]) and np.all(raw <= p[P_FMAX]):
        assert np.allclose(n, (u1, u2, u3, u4), rtol=1e-12, atol=1e-12)
    # the torques are only ever scaled down, never reversed; roll and pitch by one factor
    for a, b in ((n[1], u2), (n[2], u3), (n[3], u4)):
        assert abs(a) <= abs(b) + 1e-12 and a * b >= 0.0
    if abs(u2) > 1e-6 and abs(u3) > 1e-6:
        assert abs(n[1] / u2 - n[2] / u3) < 1e-9


def test_roll_and_pitch_come_first_then_the_thrust_then_yaw():
    p = _vehicle()
    hover = 9.81
    f = np.empty(4)
    # a roll command the rotors can carry at hover, with a yaw command they cannot carry beside it
    n = allocate(hover, 60.0, 0.0, 60.0, p, 0, f, 0)
    assert n[0] == hover and n[1] == 60.0 and 0.0 <= n[3] < 60.0
    assert np.isclose(f.max(), p[P_FMAX]) or np.isclose(f.min(), p[P_FMIN])
    # a thrust beyond four rotors at f_max gives way to roll and pitch: they are kept whole, the thrust shifted down
    n = allocate(100.0, 10.0, 10.0, 1.0, p, 0, f, 0)
    assert n[1] == 10.0 and n[2] == 10.0 and n[0] < 100.0 and np.isclose(f.max(), p[P_FMAX])
    # a roll and pitch spread wider than the rotors' range is scaled, with the thrust at mid-range
    n = allocate(9.81, 400.0, 400.0, 0.0, p, 0, f, 0)
    assert 0.0 < n[1] < 400.0 and n[1] == n[2] and np.isclose(f.min(), p[P_FMIN]) and np.isclose(f.max(), p[P_FMAX])
