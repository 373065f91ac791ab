"""Would a batch gain from flying its runs in lockstep, structure-of-arrays, the loop over runs innermost?

A measurement on the part of the step that could vectorise at all: the plant. N vehicles with held rotor forces
(different masses) are advanced for S control steps (one RK4 step of eq. 1 each, the paper's disturbance):

* per run: the engine's own ``plant_loop``, one run after the other (what the batch kernel does per run);
* lockstep: the same RK4 written over arrays ``x[12, N]``, the innermost loop over the N runs (contiguous), so
  that LLVM may vectorise it.

Both on one thread; the script checks the two agree to 1e-12 and prints steps/s and the ratio at N = 100 and
N = 10,000. The controllers' steps branch per run (the quantizer's hysteresis, the barrier's transitions, the
saturations), so they would vectorise less than the plant does; the plant's ratio bounds what lockstep can give.
Prints figures, asserts only the agreement.

Usage: python benchmarks/bench_lockstep.py [--steps S]
"""

from __future__ import annotations

import sys
import time

import numba
import numpy as np
from _machine import print_header  # benchmarks/_machine.py: the CPU and the versions
from numba import njit

from blfquad.plant.dynamics import N_STATE
from blfquad.plant.params import P_A1, P_G, Vehicle
from blfquad.scenarios.disturbance import pack_disturbance
from blfquad.simulation.engine import plant_loop


@njit(cache=True, error_model="numpy")
def lockstep(x: np.ndarray, u: np.ndarray, omega: np.ndarray, a: np.ndarray, g: float, steps: int, dt: float,
             scale: float) -> None:  # fmt: skip
    """RK4 of eq. 1 for N runs in lockstep: x (12, N), u (4, N), omega (N,), a (11, N) the drag/gyro terms."""
    n = x.shape[1]
    k = np.empty((4, N_STATE, n))
    tmp = np.empty((N_STATE, n))
    for s in range(steps):
        t = s * dt
        for stage in range(4):
            ts = t if stage == 0 else (t + 0.5 * dt if stage < 3 else t + dt)
            ct, st, ch, sh = np.cos(ts), np.sin(ts), np.cos(0.5 * ts), np.sin(0.5 * ts)
            d0, d1, d2 = scale * 0.1 * ct, scale * 0.1 * st, scale * 0.1 * st * ct
            d3, d4, d5 = scale * 0.02 * sh, scale * 0.02 * ch, scale * 0.02 * sh * ch
            src = x if stage == 0 else tmp
            kk = k[stage]
            for j in range(n):  # the runs, innermost and contiguous
                phi, th, psi = src[3, j], src[4, j], src[5, j]
                cphi, sphi, cth, sth = np.cos(phi), np.sin(phi), np.cos(th), np.sin(th)
                cpsi, spsi = np.cos(psi), np.sin(psi)
                u1 = u[0, j]
                kk[0, j], kk[1, j], kk[2, j] = src[6, j], src[7, j], src[8, j]
                kk[3, j], kk[4, j], kk[5, j] = src[9, j], src[10, j], src[11, j]
                kk[6, j] = (cphi * sth * cpsi + sphi * spsi) * u1 - a[0, j] * src[6, j] + d0
                kk[7, j] = (cphi * sth * spsi - sphi * cpsi) * u1 - a[1, j] * src[7, j] + d1
                kk[8, j] = (cphi * cth) * u1 - g - a[2, j] * src[8, j] + d2
                p_, q_, r_ = src[9, j], src[10, j], src[11, j]
                kk[9, j] = a[3, j] * q_ * r_ + a[4, j] * q_ * omega[j] - a[5, j] * p_ + d3 + u[1, j]
                kk[10, j] = a[6, j] * p_ * r_ + a[7, j] * p_ * omega[j] - a[8, j] * q_ + d4 + u[2, j]
                kk[11, j] = a[9, j] * p_ * q_ - a[10, j] * r_ + d5 + u[3, j]
            if stage < 3:
                h = 0.5 * dt if stage < 2 else dt
                for i in range(N_STATE):
                    for j in range(n):
                        tmp[i, j] = x[i, j] + h * kk[i, j]
        for i in range(N_STATE):
            for j in range(n):
                x[i, j] += dt / 6.0 * (k[0, i, j] + 2.0 * k[1, i, j] + 2.0 * k[2, i, j] + k[3, i, j])


def main() -> None:
    print_header()
    steps = int(sys.argv[sys.argv.index("--steps") + 1]) if "--steps" in sys.argv else 2000
    numba.set_num_threads(1)
    dt, dp = 1e-3, pack_disturbance("paper")
    print(f"plant only, one thread, {steps} RK4 steps per run, SVML (vectorised sin/cos): {numba.config.USING_SVML}")
    for n in (100, 10_000):
        masses = np.linspace(1.0, 1.4, n)
        packs = [Vehicle(mass=float(m)).pack() for m in masses]
        f = np.full(4, Vehicle().hover_thrust_per_rotor)
        x_run = np.zeros((n, N_STATE))
        plant_loop(x_run[0].copy(), f.copy(), 2, 1, dt, packs[0], dp)
        t0 = time.perf_counter()
        for j in range(n):
            plant_loop(x_run[j], f.copy(), steps, 1, dt, packs[j], dp)
        per_run = time.perf_counter() - t0
        x = np.zeros((N_STATE, n))
        u = np.zeros((4, n))
        u[0] = 4 * f[0] / masses
        a = np.stack([p[P_A1 : P_A1 + 11] for p in packs], axis=1).copy()
        lockstep(x.copy(), u, np.zeros(n), a, packs[0][P_G], 2, dt, 1.0)
        t0 = time.perf_counter()
        lockstep(x, u, np.zeros(n), a, packs[0][P_G], steps, dt, 1.0)
        lock = time.perf_counter() - t0
        err = np.max(np.abs(x.T - x_run))
        assert err < 1e-12, err
        total = n * steps
        print(f"  N = {n:6d}: per run {total / per_run:12,.0f} steps/s | lockstep {total / lock:12,.0f} steps/s | "
              f"ratio {per_run / lock:5.2f} | max difference {err:.1e}")


if __name__ == "__main__":
    main()
