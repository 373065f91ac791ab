"""blfquad's controllers as RotorPy controllers (blfquad/rotorpy.py, docs/rotorpy-adapter.md).

Claims: every built-in controller meets RotorPy's controller contract (the signature and the return keys and
types of RotorPy's tests/test_controllers.py); flown in RotorPy's own ``Environment.run`` it is blfquad's RotorPy
backend flight bit for bit; ``se3`` and ``ftaqc`` fly hover and a circle there within the measured bounds; a
controller at a rate measured not to fly is refused when it is built, and calls slower than that rate at the
second call; the controller steps at its own rate (held between samples, caught up when called slower); the
barrier controllers check the start; ``import blfquad.rotorpy`` gets the real RotorPy.
"""

from __future__ import annotations

import inspect
import sys
import warnings

import numpy as np
import pytest

pytest.importorskip("rotorpy")

from rotorpy.environments import Environment  # noqa: E402
from rotorpy.trajectories.circular_traj import ThreeDCircularTraj  # noqa: E402
from rotorpy.trajectories.hover_traj import HoverTraj  # noqa: E402
from rotorpy.vehicles.multirotor import Multirotor  # noqa: E402

import blfquad  # noqa: E402
from blfquad.control import registry  # noqa: E402

# blfquad.rotorpy (and with it plant/rotorpy_backend.py) is imported inside the tests, not at collection, and
# unloaded after them when it was not loaded before: tests/test_rotorpy.py checks the missing extra by removing
# the backend module from sys.modules, which does not unbind it from the blfquad.plant package
_ADAPTER_MODULES = ("blfquad.rotorpy", "blfquad.plant.rotorpy_backend")


@pytest.fixture(autouse=True, scope="module")
def _leave_the_backend_unloaded_as_found():
    import blfquad.plant

    loaded = {m for m in sys.modules if m.startswith(_ADAPTER_MODULES)}
    yield
    if not loaded:
        for name in [m for m in sys.modules if m.startswith(_ADAPTER_MODULES)]:
            del sys.modules[name]
        for package, attr in ((blfquad.plant, "rotorpy_backend"), (blfquad, "rotorpy")):
            if attr in vars(package):
                delattr(package, attr)


def as_controller(*args, **kwargs):
    """``blfquad.rotorpy.as_controller``, on the qdrone set unless told (its ``vehicle`` has no default: the
    tests of that are below, calling it directly)."""
    from blfquad.rotorpy import as_controller

    if len(args) < 2 and "quad_params" not in kwargs:
        kwargs.setdefault("vehicle", "qdrone")
    return as_controller(*args, **kwargs)


def vehicle_params(name: str) -> dict:
    from blfquad.plant.rotorpy_backend import vehicle_params

    return vehicle_params(name)


def hover_speed(params: dict) -> float:
    from blfquad.plant.rotorpy_backend import hover_speed

    return hover_speed(params)

# what RotorPy's tests/test_controllers.py checks of a controller's update
EXPECTED_UPDATE_ARGS = ["self", "t", "state", "flat_output"]
EXPECTED_RETURN_DICT = {
    "cmd_motor_speeds": np.ndarray,
    "cmd_motor_thrusts": np.ndarray,
    "cmd_thrust": float,
    "cmd_moment": np.ndarray,
    "cmd_q": np.ndarray,
    "cmd_w": np.ndarray,
    "cmd_v": np.ndarray,
    "cmd_acc": np.ndarray,
}
LEVEL = {"x": np.zeros(3), "v": np.zeros(3), "q": np.array([0.0, 0.0, 0.0, 1.0]), "w": np.zeros(3)}
FLAT0 = {"x": np.zeros(3), "x_dot": np.zeros(3), "x_ddot": np.zeros(3), "x_dddot": np.zeros(3),
         "x_ddddot": np.zeros(3), "yaw": 0.0, "yaw_dot": 0.0, "yaw_ddot": 0.0}  # fmt: skip
CENTRE = np.array([0.0, 0.0, 1.0])


def initial_state(params: dict, x0, v0=(0.0, 0.0, 0.0)) -> dict:
    return {"x": np.asarray(x0, dtype=float), "v": np.asarray(v0, dtype=float), "q": np.array([0.0, 0.0, 0.0, 1.0]),
            "w": np.zeros(3), "wind": np.zeros(3), "rotor_speeds": np.full(4, hover_speed(params))}  # fmt: skip


def trajectory(kind: str):
    """The cases of scripts/rotorpy_adapter_rates.py: hover from 0.1 m off in x, y, z; a 1 m circle at 0.1 Hz
    (0.63 m/s) from its start at rest."""
    if kind == "hover":
        return HoverTraj(x0=CENTRE), CENTRE + [0.1, -0.1, -0.1]
    traj = ThreeDCircularTraj(center=CENTRE, radius=np.array([1.0, 1.0, 0.0]), freq=np.array([0.1, 0.1, 0.0]))
    return traj, traj.update(0.0)["x"]


def run_env(ctrl, kind: str, rate: float, t_final: float, vehicle: str = "qdrone") -> dict:
    params = vehicle_params(vehicle)
    traj, x0 = trajectory(kind)
    quad = Multirotor(params)
    quad.initial_state = initial_state(params, x0)
    return Environment(vehicle=quad, controller=ctrl, trajectory=traj, sim_rate=rate).run(t_final=t_final)


def errors(res: dict) -> tuple[float, float]:
    """(max position error over the flight, max after 3 s) [m]."""
    err = np.linalg.norm(res["state"]["x"] - res["flat"]["x"], axis=1)
    return float(np.max(err)), float(np.max(err[res["time"] >= 3.0]))


# ---- the contract -------------------------------------------------------------------------------------------
def test_import_gets_the_real_rotorpy_package():
    import rotorpy

    import blfquad.rotorpy as adapter

    assert adapter.rotorpy is rotorpy and hasattr(rotorpy, "environments") and adapter.__name__ == "blfquad.rotorpy"


@pytest.mark.parametrize("name", sorted(registry.SPECS))
def test_every_controller_meets_rotorpys_controller_contract(name):
    """As RotorPy's test_controllers checks its own: update(self, t, state, flat_output) -> dict with every
    key of its EXPECTED_RETURN_DICT of its type; the thrusts are k_eta Omega^2 and sum to cmd_thrust."""
    ctrl = as_controller(name, vehicle="crazyflie", rate_hz=1000, check_rate=False)
    assert list(inspect.signature(type(ctrl).update).parameters) == EXPECTED_UPDATE_ARGS
    assert callable(ctrl.reset)
    cmd = ctrl.update(0.0, dict(LEVEL), dict(FLAT0))
    assert isinstance(cmd, dict)
    for key, kind in EXPECTED_RETURN_DICT.items():
        assert key in cmd, key
        assert isinstance(cmd[key], kind), (key, type(cmd[key]))
    assert [np.shape(cmd[k]) for k in EXPECTED_RETURN_DICT] == [(4,), (4,), (), (3,), (4,), (3,), (3,), (3,)]
    params = vehicle_params("crazyflie")
    np.testing.assert_allclose(cmd["cmd_thrust"], np.sum(cmd["cmd_motor_thrusts"]), rtol=1e-12)
    if not registry.SPECS[name].barrier:  # quantized (paper: rho = 0.9); ftaqc starts at its u_3 floor g/2
        np.testing.assert_allclose(cmd["cmd_thrust"], params["mass"] * 9.81, rtol=0.05)
    np.testing.assert_allclose(cmd["cmd_motor_thrusts"], params["k_eta"] * cmd["cmd_motor_speeds"] ** 2, rtol=1e-12)
    np.testing.assert_allclose(cmd["cmd_q"], [0.0, 0.0, 0.0, 1.0], atol=1e-6)
    second = ctrl.update(0.001, dict(LEVEL), dict(FLAT0))
    assert second["cmd_motor_speeds"] is not cmd["cmd_motor_speeds"]  # fresh arrays: RotorPy keeps every one


# ---- flights in RotorPy's own loop --------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["pid", "ftaqc"])
def test_environment_run_is_blfquads_rotorpy_backend_flight_bit_for_bit(name):
    """The same conversions, the same RotorPy step per control interval: RotorPy's loop flying the adapter and
    blfquad's loop flying RotorPy's Multirotor (plant.backend = "rotorpy") give the same states."""
    x0 = [0.1, -0.1, 0.9]
    res = run_env(as_controller(name, rate_hz=1000), "hover", 1000, 0.5)
    sets = ['plant.backend="rotorpy"', 'reference.kind="hover"', "reference.altitude_m=1", 'disturbance.kind="none"',
            f"initial.position={x0}", "duration_s=0.5"]  # fmt: skip
    ref = blfquad.simulate("paper", name, sets=sets)
    xb = np.c_[ref.column("x"), ref.column("y"), ref.column("z")]
    assert np.array_equal(res["state"]["x"][: ref.samples], xb)


HOVER_START = float(np.linalg.norm([0.1, -0.1, -0.1]))  # the hover's initial error, 0.173 m
# bounds from the measured flights (6 s, qdrone set, scripts/rotorpy_adapter_rates.py's cases), with about 30 %
# headroom: (max error over the flight, max error after 3 s) [m]. Measured: se3 hover 100 Hz 0.173 (the start) /
# 0.0187, se3 circle 100 Hz 0.164 / 0.0223, ftaqc hover 500 Hz 0.173 / 0.0187, ftaqc circle 500 Hz 0.158 / 0.0307
FLIGHTS = {
    ("se3", "hover", 100): (HOVER_START, 0.025),
    ("se3", "circle", 100): (0.18, 0.03),
    ("ftaqc", "hover", 500): (HOVER_START, 0.025),
    ("ftaqc", "circle", 500): (0.17, 0.04),
}


@pytest.mark.parametrize(("name", "kind", "rate"), list(FLIGHTS))
def test_se3_and_ftaqc_fly_hover_and_a_circle_in_environment_run(name, kind, rate):
    """se3 at RotorPy's default 100 Hz, ftaqc at the lowest rate that flies the qdrone set (500 Hz): to the end
    of the run, the hover never farther than its start and both within the measured bounds after 3 s."""
    res = run_env(as_controller(name, rate_hz=rate), kind, rate, 6.0)
    assert res["exit"].name == "TIMEOUT"
    worst, late = errors(res)
    bound, bound_late = FLIGHTS[(name, kind, rate)]
    assert worst <= bound + 1e-9 and late < bound_late, (worst, late)


# ---- rates --------------------------------------------------------------------------------------------------
def test_a_rate_that_was_measured_not_to_fly_is_refused_when_built():
    from blfquad.rotorpy import MIN_RATE_HZ

    low = MIN_RATE_HZ["qdrone"]["ftaqc"]
    assert low > 100.0
    msg = rf"ftaqc cannot fly the RotorPy qdrone set at 100 Hz \(measured: it falls\).* flies it is {low:g} Hz"
    with pytest.raises(ValueError, match=msg):
        as_controller("ftaqc", rate_hz=100)
    as_controller("ftaqc", rate_hz=low)
    as_controller("ftaqc", rate_hz=100, check_rate=False)  # lifted
    with pytest.raises(ValueError, match="ftaqc flies the RotorPy crazyflie set at none of the measured rates"):
        as_controller("ftaqc", vehicle="crazyflie", rate_hz=1000)
    assert MIN_RATE_HZ["hummingbird"]["ftaqc"] == 100.0  # the rotor lag decides: 5 ms there, 30 ms on qdrone
    as_controller("ftaqc", vehicle="hummingbird", rate_hz=100)
    # a custom or modified vehicle: the lowest rate over the measured sets (100 Hz for ftaqc)
    modified = as_controller("ftaqc", sets=["plant.motor_tau_s=0.01"], rate_hz=100)
    custom_params = dict(vehicle_params("hummingbird"), mass=0.55)  # a set's dict as it is is that set (below)
    custom = as_controller("ftaqc", vehicle=custom_params, rate_hz=100)
    assert modified.stock is None and custom.stock is None
    with pytest.raises(ValueError, match=r"cannot fly any RotorPy set \(this vehicle is custom.* at 50 Hz .* 100 Hz"):
        as_controller("ftaqc", vehicle=custom_params, rate_hz=50)


def test_calls_slower_than_the_lowest_rate_that_flies_are_refused_at_the_second_call():
    ctrl = as_controller("ftaqc", rate_hz=1000)
    ctrl.update(0.0, dict(LEVEL), dict(FLAT0))
    # 100 Hz is a measured rate (ftaqc falls there on the qdrone): the message says so, not "not measured"
    msg = r"^update calls: every 10 ms \(100 Hz\), slower than rate_hz 1000: .*ftaqc cannot fly the RotorPy qdrone"
    with pytest.raises(ValueError, match=msg + r" set at 100 Hz \(measured: it falls\)"):
        ctrl.update(0.01, dict(LEVEL), dict(FLAT0))


def test_the_controller_steps_at_its_own_rate_held_between_samples_and_caught_up_when_called_slower():
    ctrl = as_controller("pid", rate_hz=100)
    for i in range(25):  # RotorPy at 1 kHz, the controller at 100 Hz
        ctrl.update(i * 0.001, dict(LEVEL), dict(FLAT0))
    assert ctrl.steps == 3  # t = 0, 0.01, 0.02
    ctrl.update(0.0299999999, dict(LEVEL), dict(FLAT0))  # RotorPy's running-sum time: within 1e-6 samples
    assert ctrl.steps == 4
    slow = as_controller("pid", rate_hz=500)
    slow.update(0.0, dict(LEVEL), dict(FLAT0))
    with pytest.warns(RuntimeWarning, match="steps 5 samples per call"):
        slow.update(0.01, dict(LEVEL), dict(FLAT0))
    assert slow.steps == 6
    slow.update(0.0, dict(LEVEL), dict(FLAT0))  # time went back: a new flight
    assert slow.steps == 1


def test_the_held_command_in_a_faster_environment_flies_as_the_controller_rate_does():
    """ftaqc at 500 Hz in RotorPy at 1 kHz (the command held for two RotorPy steps) flies the hover as at 500 Hz
    (measured: 0.0187 m after 3 s)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        res = run_env(as_controller("ftaqc", rate_hz=500), "hover", 1000, 4.0)
    assert res["exit"].name == "TIMEOUT"
    worst, late = errors(res)
    assert worst <= HOVER_START + 1e-9 and late < 0.025, (worst, late)
    speeds = res["control"]["cmd_motor_speeds"]
    assert np.array_equal(speeds[0::2][:100], speeds[1::2][:100])  # held between the controller's samples


def test_a_barrier_controller_refuses_a_start_outside_its_initial_barrier():
    ctrl = as_controller("ftaqc", rate_hz=1000)
    flat = dict(FLAT0, x=np.array([2.0, 0.0, 0.0]))  # 2 m off: outside Phi_{1,1}(0) = 1.5 m
    with pytest.raises(ValueError, match=r"ftaqc at its first call: .*x error .* Phi_\{1,1\}\(0\)"):
        ctrl.update(0.0, dict(LEVEL), flat)


# ---- issue 24: the vehicle named or recognized, its dict through the rate table, the default rate, messages --
def test_the_vehicle_must_be_named_and_a_mismatch_with_the_multirotors_dict_is_refused():
    from blfquad.rotorpy import as_controller as bare

    with pytest.raises(ValueError, match=r"^vehicle: required, the adapter cannot see the Multirotor"):
        bare("se3")
    with pytest.raises(ValueError, match=r"^vehicle: 'qdrone', but the Multirotor's quad_params is RotorPy's crazy"):
        bare("se3", vehicle="qdrone", quad_params=vehicle_params("crazyflie"))
    modified = dict(vehicle_params("hummingbird"), mass=0.6)
    with pytest.raises(ValueError, match="not that set"):
        bare("se3", vehicle="hummingbird", quad_params=modified)
    assert bare("se3", vehicle="hummingbird", quad_params=vehicle_params("hummingbird")).stock == "hummingbird"
    alone = bare("se3", quad_params=vehicle_params("crazyflie"))  # the Multirotor's dict is the vehicle
    assert alone.stock == "crazyflie" and alone.vehicle.mass == pytest.approx(vehicle_params("crazyflie")["mass"])
    with pytest.raises(ValueError, match=r"^vehicle: a RotorPy set's name"):
        bare("se3", vehicle="bebop")


@pytest.mark.parametrize("name", ["pid", "ftaqc"])
def test_rotorpys_own_dict_goes_through_the_same_rate_table(name):
    from rotorpy.vehicles.crazyflie_params import quad_params

    from blfquad.rotorpy import stock_name

    assert stock_name(dict(quad_params)) == "crazyflie"  # RotorPy's own module's dict is the named set
    with pytest.raises(ValueError, match=f"{name} (cannot fly|flies) the RotorPy crazyflie set"):
        as_controller(name, vehicle=dict(quad_params), rate_hz=100)  # accepted at 100 Hz before, and fell


def test_the_default_rate_is_the_lowest_measured_one_that_flies():
    from blfquad.rotorpy import MIN_RATE_HZ

    for vehicle, table in MIN_RATE_HZ.items():
        for name, low in table.items():
            if low is None:
                with pytest.raises(ValueError, match="at none of the measured rates"):
                    as_controller(name, vehicle=vehicle)
            else:
                assert as_controller(name, vehicle=vehicle).rate_hz == low, (vehicle, name)
    assert as_controller("ftaqc", vehicle=vehicle_params("hummingbird")).rate_hz == 100.0  # recognized
    # a modified set: the highest of the sets' lowest rates (ftaqc flew qdrone from 500 Hz, hummingbird from 100)
    assert as_controller("ftaqc", vehicle="qdrone", sets=["plant.motor_tau_s=0.01"]).rate_hz == 500.0


def test_a_hover_started_half_a_metre_off_at_rest_is_refused_about_the_position():
    ctrl = as_controller("ftaqc", rate_hz=1000)
    state = dict(LEVEL, x=np.array([0.5, 0.0, 0.0]))  # inside Phi_{1,1}(0) = 1.5 m, at rest
    with pytest.raises(ValueError) as info:
        ctrl.update(0.0, state, dict(FLAT0))
    msg = str(info.value)
    assert msg.startswith("ftaqc at its first call: the RotorPy initial state's position: the initial x error +0.5 m")
    assert "start within 0.441 m of the reference" in msg and "velocity" not in msg.split(":")[1]
