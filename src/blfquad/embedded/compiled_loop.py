"""The SIL flight on the native plant, compiled: the engine's loop (simulation/engine.py ``_fly``) with the C
library's step, called through a ctypes function pointer, in the place of the numba step.

Everything per sample but the step is the engine's own compiled code (the reference, the sensing, the booking of
the link, :func:`~blfquad.simulation.engine.finish_sample`'s bookkeeping and RK4 plant), so the flight is the
engine's, bit for bit in float64 (tests/test_embedded.py). The step's function is an argument, not a global, so
that numba caches the loop (a global function pointer would be baked into the machine code); the library's
buffers (``lib``: its measurement, reference, output and state in its precision, and their addresses) are
allocated by the caller. The Python closed loop (simulation/loop.py) flies the RotorPy plant instead.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from blfquad.compiled import hot
from blfquad.control.common import OUT_SIZE, S_SENT
from blfquad.plant.params import P_SENS
from blfquad.plant.sensing import SP_SIZE, measure, seed_sensor
from blfquad.scenarios.reference import reference
from blfquad.simulation import engine as en
from blfquad.vectors import N_STATE, REF_SIZE


@hot()
def fly_c(
    step, lib: tuple, ctrl: tuple, plant: tuple, run: tuple, log: np.ndarray, res: np.ndarray, scratch: tuple
) -> None:
    """The engine's ``_fly`` with ``step(t, meas, ref, cs, out)`` (the library's ``blfq_step_flat``, its own
    parameters compiled in) on the buffers of ``lib = (meas, ref, out, cs, their four addresses)``; the step's
    notes of the quantizer's transmissions (``S_SENT``) are moved into ``ctrl``'s ``cs`` for the booking."""
    mb, rb, ob, ccs, pm, pr, pcs, po = lib
    cp, cs = ctrl
    pp, dp, x, f = plant
    rp, n_ctrl, n_sub, plant_dt, box = run
    ref, out, meas, f_cmd, e, u, work, dummy, book = scratch
    h = plant_dt * n_sub
    do_log = log.shape[0] > 0
    sp = pp[P_SENS : P_SENS + SP_SIZE]
    seed_sensor(sp)
    en.begin_summary(cp, res)
    for k in range(n_ctrl):
        t = k * h
        reference(t, rp, ref)
        measure(k, t, h, x, meas, sp, f)
        for j in range(N_STATE):
            mb[j] = meas[j]
        for j in range(REF_SIZE):
            rb[j] = ref[j]
        step(t, pm, pr, pcs, po)
        for j in range(OUT_SIZE):
            out[j] = ob[j]
        for j in range(6):
            cs[S_SENT + j] = ccs[S_SENT + j]
            ccs[S_SENT + j] = 0.0
        en.book_link(cs, book)
        row = log[k] if do_log else dummy
        if en.finish_sample(k, plant, run, scratch, res, row):
            break
    en.end_summary(cp, book, res)


@njit(cache=True, error_model="numpy")
def run_closed_loop_c(
    step, lib: tuple, ctrl: tuple, plant: tuple, run: tuple, log: np.ndarray, res: np.ndarray
) -> None:
    """:func:`fly_c` with the loop's work arrays allocated once a flight (the engine's ``_closed_loop``)."""
    fly_c(step, lib, ctrl, plant, run, log, res, en._new_scratch())
