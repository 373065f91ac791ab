"""blfquad against RotorPy on the same flight: a 1 m circle (period 10 s) for 10 s, the QDrone of Table 1, an
SE(3) controller (RotorPy's SE3Control in RotorPy; blfquad's compiled `se3`, the same law and gains, and
`ftaqc`), both in this run. Two comparisons, steps per second and ratios:

* the same step on both sides: RotorPy's ``Environment`` at ``sim_rate`` 1/h (one solve_ivp call and one
  controller call per step) against blfquad at ``control_dt_s = plant_dt_s = h`` (one RK4 step per control
  step), for h = 10 ms (RotorPy's default rate) and h = 1 ms (the paper's control rate);
* each at its natural step: RotorPy at its default 100 Hz against blfquad at the paper preset's 1 ms control
  and 1 ms plant step (10x more steps per simulated second).

Needs the `rotorpy` extra. Usage: python benchmarks/bench_rotorpy.py [--repeat N]
"""

from __future__ import annotations

import sys
import time

import numpy as np
from _machine import print_header  # benchmarks/_machine.py: the CPU and the versions

PERIOD_S, RADIUS_M, ALTITUDE_M, DURATION_S, RATE_HZ = 10.0, 1.0, 1.0, 10.0, 100.0


def rotorpy_flight(rate_hz: float = RATE_HZ) -> tuple[float, int]:
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.environments import Environment
    from rotorpy.trajectories.circular_traj import ThreeDCircularTraj
    from rotorpy.vehicles.multirotor import Multirotor

    from blfquad.plant.qdrone_rotorpy_params import quad_params

    params = dict(quad_params)
    hover = np.sqrt(params["mass"] * 9.81 / (4 * params["k_eta"]))
    start = {
        "x": np.array([RADIUS_M, 0.0, ALTITUDE_M]),
        "v": np.zeros(3),
        "q": np.array([0, 0, 0, 1.0]),
        "w": np.zeros(3),
        "wind": np.zeros(3),
        "rotor_speeds": np.full(4, hover),
    }
    env = Environment(
        vehicle=Multirotor(params, initial_state=start),
        controller=SE3Control(params),
        trajectory=ThreeDCircularTraj(
            center=np.array([0.0, 0.0, ALTITUDE_M]),
            radius=np.array([RADIUS_M, RADIUS_M, 0.0]),
            freq=np.array([1 / PERIOD_S, 1 / PERIOD_S, 0.0]),
        ),
        sim_rate=rate_hz,
    )
    t0 = time.perf_counter()
    out = env.run(t_final=DURATION_S, plot=False, animate_bool=False, verbose=False)
    wall = time.perf_counter() - t0
    return wall, len(out["time"])


def blfquad_flight(controller: str, repeat: int, plant_dt: float, control_dt: float) -> tuple[float, int]:
    import blfquad

    sets = [
        'reference.kind="circle"',
        f"reference.period_s={PERIOD_S}",
        f"reference.radius_m={RADIUS_M}",
        f"reference.altitude_m={ALTITUDE_M}",
        "reference.yaw_amp_rad=0.0",
        f"duration_s={DURATION_S}",
        f"control_dt_s={control_dt}",
        f"plant_dt_s={plant_dt}",
        'disturbance.kind="none"',
        "quantizer.enabled=false",
    ]
    blfquad.simulate("paper", controller, sets=sets, log=False)  # compile / load the cache
    best = np.inf
    for _ in range(repeat):
        r = blfquad.simulate("paper", controller, sets=sets, log=False)
        best = min(best, r.wall_time_s)
    return best, r.samples


def main() -> None:
    print_header()
    repeat = int(sys.argv[sys.argv.index("--repeat") + 1]) if "--repeat" in sys.argv else 5
    print(f"same flight: circle r = {RADIUS_M} m, period {PERIOD_S} s, {DURATION_S} s; steps/s (best of runs)")
    rotorpy = {}
    for rate in (100.0, 1000.0):
        wall, steps = min(rotorpy_flight(rate) for _ in range(2))
        rotorpy[rate] = steps / wall
        print(f"  RotorPy Multirotor + SE3Control at {rate:5.0f} Hz: {wall:8.3f} s for {steps} steps = "
              f"{rotorpy[rate]:10,.0f} steps/s")
    print("the same step on both sides (blfquad: control_dt_s = plant_dt_s = h):")
    for rate in (100.0, 1000.0):
        for c in ("se3", "ftaqc"):
            wall, steps = blfquad_flight(c, repeat, 1 / rate, 1 / rate)
            r = steps / wall
            print(f"  h = {1e3 / rate:4.1f} ms  blfquad {c:5s}: {r:12,.0f} steps/s = {r / rotorpy[rate]:7.0f}x RotorPy")
    print("each at its natural step (RotorPy 100 Hz; blfquad the paper preset's 1 ms control, 1 ms RK4):")
    for c in ("se3", "ftaqc"):
        wall, steps = blfquad_flight(c, repeat, 0.001, 0.001)
        r = steps / wall
        print(f"  blfquad {c:5s}: {r:12,.0f} steps/s = {r / rotorpy[100.0]:7.0f}x RotorPy's steps/s; a simulated "
              f"second costs {1000 / r * 1e3:.2f} ms against RotorPy's {100 / rotorpy[100.0] * 1e3:.0f} ms "
              f"({(100 / rotorpy[100.0]) / (1000 / r):.0f}x)")


if __name__ == "__main__":
    main()
