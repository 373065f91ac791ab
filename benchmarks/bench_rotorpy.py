"""blfquad against RotorPy on the same flight: a 1 m circle (period 10 s) at 100 Hz control for 10 s, the QDrone
of Table 1, an SE(3) controller (RotorPy's SE3Control in RotorPy; blfquad's compiled `se3`, the same law and
gains, on the native RK4 plant at 1 ms, and at 10 ms, one RK4 step per control step as RotorPy takes one
solve_ivp call per step). Both in this script run; prints steps per second and the ratios.
Needs the `rotorpy` extra. Usage: python benchmarks/bench_rotorpy.py [--repeat N]
"""

from __future__ import annotations

import sys
import time

import numpy as np

PERIOD_S, RADIUS_M, ALTITUDE_M, DURATION_S, RATE_HZ = 10.0, 1.0, 1.0, 10.0, 100.0


def rotorpy_flight() -> tuple[float, int]:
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
        sim_rate=RATE_HZ,
    )
    t0 = time.perf_counter()
    out = env.run(t_final=DURATION_S, plot=False, animate_bool=False, verbose=False)
    wall = time.perf_counter() - t0
    return wall, len(out["time"])


def blfquad_flight(controller: str, repeat: int, plant_dt: float) -> tuple[float, int]:
    import blfquad

    sets = [
        'reference.kind="circle"',
        f"reference.period_s={PERIOD_S}",
        f"reference.radius_m={RADIUS_M}",
        f"reference.altitude_m={ALTITUDE_M}",
        "reference.yaw_amp_rad=0.0",
        f"duration_s={DURATION_S}",
        f"control_dt_s={1 / RATE_HZ}",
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
    repeat = int(sys.argv[sys.argv.index("--repeat") + 1]) if "--repeat" in sys.argv else 5
    walls = [rotorpy_flight() for _ in range(2)]
    rp_wall, rp_steps = min(walls)
    rp_rate = rp_steps / rp_wall
    print(f"same flight: circle r = {RADIUS_M} m, period {PERIOD_S} s, {DURATION_S} s at {RATE_HZ:.0f} Hz control")
    print(f"RotorPy Multirotor + SE3Control: {rp_wall:8.3f} s for {rp_steps} steps = {rp_rate:12,.0f} steps/s")
    for plant_dt in (0.001, 1 / RATE_HZ):
        for c in ("se3", "ftaqc"):
            wall, steps = blfquad_flight(c, repeat, plant_dt)
            rate = steps / wall
            print(
                f"blfquad {c:5s} (RK4 at {plant_dt * 1e3:4.1f} ms): {wall:8.5f} s for {steps} steps = "
                f"{rate:12,.0f} steps/s = {rate / rp_rate:8.0f}x RotorPy"
            )


if __name__ == "__main__":
    main()
