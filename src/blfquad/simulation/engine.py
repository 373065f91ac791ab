"""The compiled closed loop: a fixed-step RK4 plant (eq. 1) with the controller sampled every control step and
its rotor commands held in between (zero-order hold).

One call of :func:`run_closed_loop` flies one vehicle from t = 0 for ``n_ctrl`` control samples. Each sample k
(time t_k = k h): evaluate the reference, measure the state, step the controller (which returns rotor force
commands), clip them to the rotor limits, then advance the plant ``n_sub`` RK4 steps of ``plant_dt`` (rotor
forces follow the commands through an optional first-order lag). Per sample it updates running metrics (maximum
and sum of squares of the tracking errors, from the sample of ``metrics.from_s`` on), counts constraint
violations (|z_{i,1}| >= Phi_{i,1} or |z_{i,2}| >= Phi_{i,2}), and checks divergence: a non-finite value, a tilt
|phi| or |theta| >= 90 degrees, or the position leaving the box. Nothing allocates per step; the log is optional
(a 0-row array turns it off).

**One compiled engine per controller.** The loop is written once (:func:`_fly`, a plain Python function that
calls a placeholder ``_step``); :func:`closed_loop` makes a copy of it per registered controller with ``_step``
bound to that controller's compiled step and its own name (``fly_ftaqc``, ``run_closed_loop_ftaqc``), compiled
with ``cache=True``: a run compiles its own controller only, and numba caches each engine in its own files. The
first compilation of an engine prints one line to stderr (:func:`announce_compile`).

**The hot path counts no references and inlines by rule.** Everything the loop runs per step is ``@hot``
(blfquad/compiled.py), without numba's reference counting; :func:`_closed_loop`, the engine's entry, allocates the
loop's work arrays once a flight. Composites (the stages of control/common.py, ``pid_axis``, ftaqc's channel
steps, the RK4 step, the measurement, :func:`record_sample`'s steps, :func:`finish_sample`, ftaqc-lag's parts)
are ``forceinline=True``: compiled once, cached, and inlined by LLVM (the same operations in the same order, so
bit-identical results); small leaves (quantizer and boundary fast paths, filters, the RBF block,
:func:`~blfquad.plant.native.advance_plant`) are ``inline="always"``; the out-of-line slow paths set
``forceinline=False`` explicitly. A channel or axis index is passed as ``np.int64`` (a literal would compile a
function once per value). Why, with the measurements: docs/performance.md ("The engine's design, measured").

The engine owns the bench's bookkeeping of the link (``BK_*``: transmissions and the histogram of the levels
sent, per quantizer slot), booked after each step from what the step noted in ``cs[S_SENT:]``
(:func:`book_link`); the controller's state holds what the controller needs.
"""

from __future__ import annotations

import contextlib
import sys
import threading
import types
from collections.abc import Callable, Iterator

import numpy as np
from numba import njit
from numba.core import event

from blfquad.compiled import counts_references, hot
from blfquad.control import registry
from blfquad.control.common import (
    ATT_PHI,
    ATT_THETA,
    H_DT,
    H_FROM_K,
    H_QON,
    H_QPLACE,
    OUT_ATT,
    OUT_F,
    OUT_PHI1,
    OUT_PHI2,
    OUT_SIZE,
    OUT_U,
    OUT_XI,
    OUT_Z1,
    OUT_Z2,
    S_SENT,
    tracking_error_e1,
)
from blfquad.layout import Layout
from blfquad.plant.native import advance_plant
from blfquad.plant.params import P_FMAX, P_FMIN, P_SENS
from blfquad.plant.sensing import SP_SIZE, measure, seed_sensor
from blfquad.scenarios.reference import reference
from blfquad.simulation import actuation
from blfquad.simulation.actuation import AC_SIZE
from blfquad.vectors import N_STATE, REF_SIZE, X_PHI, X_THETA, X_VX, X_X, X_Y, X_Z

CONTROLLER_IDS = registry.IDS  # name -> id (the registration order), live: a registered controller appears
CONTROLLER_NAMES = registry.NAMES  # id -> name

STATUS_OK = 0
STATUS_DIVERGED = 1
STATUS_VIOLATED = 2
STATUS_CONTROLLER_ERROR = 3  # a Python controller raised (simulation/loop.py; the compiled loops never set it)

# diverged reasons
WHY_NONE = 0
WHY_NONFINITE = 1
WHY_TILT = 2
WHY_BOX = 3

# ---- log columns ---------------------------------------------------------------------------------------------------
LOG = Layout(
    "L_",
    0,
    [
        ("T", 1, "time t_k of the sample [s]"),
        ("X", N_STATE, "the true state, X_* (blfquad/vectors.py) [X_* units]"),
        ("REF", REF_SIZE, "the reference, REF_* (blfquad/vectors.py) [REF_* units]"),
        ("OUT", OUT_SIZE, "the controller's outputs, OUT_* (control/common.py) [OUT_* units]"),
        ("F", 4, "4 rotor force commands, clipped to the rotor limits [N]"),
        ("EST", N_STATE, "the state the controller was given (the sensor's estimate), X_* [X_* units]"),
    ],
    size="L_SIZE",
)
(
    L_T, L_X, L_REF, L_OUT, L_F, L_EST, L_SIZE
) = LOG.offsets()
LOG.check(globals())

# ---- summary vector returned by run_closed_loop (decoded by simulation/summary.py) ---------------------------------
SUMMARY = Layout(
    "R_",
    0,
    [
        ("STATUS", 1, "STATUS_OK, STATUS_DIVERGED, STATUS_VIOLATED or STATUS_CONTROLLER_ERROR [1]"),
        ("STATUS_K", 1, "sample index of the divergence (or -1) [control samples]"),
        ("WHY", 1, "why it diverged: WHY_NONE, WHY_NONFINITE, WHY_TILT or WHY_BOX [1]"),
        ("FIRST_VIOL_K", 1, "first violating sample (or -1) [control samples]"),
        ("VIOL", 1, "number of violating samples [samples]"),
        ("VIOL_CH", 1, "channel (0..5) of the first violation, -1 if none [1]"),
        ("MIN_MARGIN", 1, "min over samples and channels of (Phi - |z|)/Phi [1]"),
        ("SAMPLES", 1, "samples flown [samples]"),
        ("SAT", 1, "samples with a rotor command clipped by the rotor limits [samples]"),
        ("MAXE", 6, "6 max |e| [m, then rad]"),
        ("SSE", 6, "6 sums of e^2 [m^2, then rad^2]"),
        ("SAT_K", 1, "first sample with a rotor command clipped (or -1) [control samples]"),
        ("SAT_ROTOR", 1, "which rotor (0..3) was clipped first (or -1) [1]"),
        ("MIN_MARGIN_RAW", 1, "min (Phi - |e|)/Phi over the raw errors of the true state: e_{i,1}, x_{i,2} - xi_i [1]"),
        ("VIOL_RAW", 1, "samples where a raw error is outside its barrier [samples]"),
        ("FROM_K", 1, "the first sample the running metrics (R_MAXE, R_SSE) count: cp[H_FROM_K] (metrics.from_s) "
         "[control samples]"),
        ("MSAMPLES", 1, "the samples they counted (the RMSVTE's denominator) [samples]"),
        ("LINK", 1, "1 when the quantizer was on (the link figures apply), else 0 [1]"),
        ("LINK_CH", 1, "channels on the link: 6 (placement channels: u_1..u_6) or 4 (commands, or no quantizer) [1]"),
        ("TX", 6, "6 transmissions per quantizer slot [1]"),
        ("LEVELS", 6, "6 distinct levels transmitted per slot (signed; codes beyond +-HIST_HALF share a bin) [1]"),
        ("ENTROPY", 6, "6 entropies [bits] of the transmitted levels per slot (their empirical distribution)"),
        ("ACT", AC_SIZE, "the actuation accumulators (simulation/actuation.py ACTUATION) [AC_* units]"),
        ("EST_SSE", N_STATE, "sums over the samples of (estimate - truth)^2 per state, X_* [X_* units squared]"),
        ("DIV_CH", 1, "the state X_* whose check ended a diverged flight (-1: a non-finite command, or none) [1]"),
        ("BLOWUP_K", 1, "first sample where a margin fell below MARGIN_FLOOR (an error beyond twice its barrier), "
         "or -1 [control samples]"),
        ("BLOWUP_CH", 1, "its channel (0..5), or -1 [1]"),
        ("MARGIN_PRE", 1, "R_MIN_MARGIN over the samples before R_BLOWUP_K (inf: no blow-up, see R_MIN_MARGIN) [1]"),
        ("MARGIN_RAW_PRE", 1, "R_MIN_MARGIN_RAW over the samples before R_BLOWUP_K (inf: no blow-up) [1]"),
    ],
    size="R_SIZE",
)
(
    R_STATUS, R_STATUS_K, R_WHY, R_FIRST_VIOL_K, R_VIOL, R_VIOL_CH, R_MIN_MARGIN, R_SAMPLES, R_SAT, R_MAXE, R_SSE,
    R_SAT_K, R_SAT_ROTOR, R_MIN_MARGIN_RAW, R_VIOL_RAW, R_FROM_K, R_MSAMPLES, R_LINK, R_LINK_CH, R_TX, R_LEVELS,
    R_ENTROPY, R_ACT, R_EST_SSE, R_DIV_CH, R_BLOWUP_K, R_BLOWUP_CH, R_MARGIN_PRE, R_MARGIN_RAW_PRE, R_SIZE
) = SUMMARY.offsets()
# a margin below this (|e| > 2 Phi) marks where a diverging flight's errors blew up: a diverged flight reports its
# margins up to that sample (the plant's checks end it later, after internal states have run to 1e75)
MARGIN_FLOOR = -1.0
SUMMARY.check(globals())


# ---- the bench's own bookkeeping of the link, kept by the engine (not the controller's state) -------------------
HIST_HALF = 255  # signed codes beyond +-HIST_HALF share the end bins (|u| > u_min rho^-127: 6.6e5 u_min)
HIST_BINS = 2 * HIST_HALF + 1

BOOK = Layout(
    "BK_",
    0,
    [
        ("TX", 6, "6 transmissions per quantizer slot [1]"),
        ("HIST", 6 * HIST_BINS, "6 x HIST_BINS counts of the levels sent, by signed code (HIST_HALF + s code) [1]"),
    ],
    size="BK_SIZE",
)
(BK_TX, BK_HIST, BK_SIZE) = BOOK.offsets()
BOOK.check(globals())


class _BySpec:
    """A read-only view ``key -> attr`` of the registered specs (by id for STEPS, by name for COMPILE_S)."""

    def __init__(self, attr: str, by_id: bool) -> None:
        self.attr, self.by_id = attr, by_id

    def __getitem__(self, key: int | str) -> object:
        name = registry.NAMES[key] if self.by_id else key
        return getattr(registry.SPECS[name], self.attr)


STEPS = _BySpec("step", by_id=True)
"""The compiled step of each registered controller, by id: ``step(t, meas, ref, cp, cs, out)``."""

COMPILE_S = _BySpec("compile_s", by_id=False)
"""Seconds the first compilation of a controller's engine takes (its spec's estimate, measured with numba 0.68.1
on this project's 2-core VM, benchmarks/bench_closed_loop.py): the estimate of the line printed while compiling."""
BATCH_COMPILE_S = 6  # what a batch kernel adds to its engine


def controller_step(
    cid: int, t: float, meas: np.ndarray, ref: np.ndarray, cp: np.ndarray, cs: np.ndarray, out: np.ndarray
) -> None:
    """One sample of built-in controller ``cid`` (CONTROLLER_IDS), from Python: compiles that controller only."""
    STEPS[cid](t, meas, ref, cp, cs, out)


@hot(inline="always")
def tracking_errors(x: np.ndarray, ref: np.ndarray, out: np.ndarray, e: np.ndarray) -> None:
    """e_{i,1} for the six channels (control/common.py :func:`tracking_error_e1`): roll and pitch against the
    attitude references the controller extracted (eqs. 49-50, ``out[OUT_ATT:]``), as in Figures 8-9."""
    tracking_error_e1(x, ref, out[OUT_ATT + ATT_PHI], out[OUT_ATT + ATT_THETA], e)


@hot(inline="always")
def new_minimum_possible(d: float, phi: float, m: float) -> bool:
    """False only when the margin d / phi cannot be below the running minimum m: d exceeds m phi by more than
    the rounding of the product (a relative 1e-15, and 1e-300 for the subnormals), so d / phi > m exactly and its
    rounded quotient is >= m. Then the division is skipped; the minimum kept is the same, bit for bit."""
    if not (phi > 0.0 and m < np.inf):
        return True
    t = m * phi
    return not d > t + abs(t) * 1e-15 + 1e-300


@hot(forceinline=True)
def clip_commands(k: int, out: np.ndarray, pp: np.ndarray, f_cmd: np.ndarray, res: np.ndarray) -> bool:
    """Clip the rotor commands out[OUT_F:] to the rotor limits of ``pp`` into ``f_cmd`` and count the samples
    with a clipped command (the first one and its rotor too). False when a command is not finite."""
    fmin, fmax = pp[P_FMIN], pp[P_FMAX]
    clipped = False
    finite = True
    for j in range(4):
        c = out[OUT_F + j]
        if not np.isfinite(c):
            finite = False
        if c < fmin:
            c = fmin
            clipped = True
        elif c > fmax:
            c = fmax
            clipped = True
        f_cmd[j] = c
    actuation.accumulate(k, out, OUT_F, f_cmd, out[OUT_U], fmax, res, R_ACT)
    if clipped:
        res[R_SAT] += 1.0
        if res[R_SAT_K] < 0.0:
            res[R_SAT_K] = k
            for j in range(4):
                if f_cmd[j] != out[OUT_F + j] and res[R_SAT_ROTOR] < 0.0:
                    res[R_SAT_ROTOR] = j
    return finite


@hot(forceinline=True)
def count_errors(k: int, e: np.ndarray, res: np.ndarray) -> None:
    """The running metrics of the tracking errors ``e``: their maximum and their sum of squares, from the first
    sample of the metric window (``metrics.from_s``) on."""
    if k < res[R_FROM_K]:
        return
    res[R_MSAMPLES] += 1.0
    for i in range(6):
        ae = abs(e[i])
        if ae > res[R_MAXE + i]:
            res[R_MAXE + i] = ae
        res[R_SSE + i] += e[i] * e[i]


@hot(forceinline=True)
def check_constraints(k: int, x: np.ndarray, out: np.ndarray, e: np.ndarray, res: np.ndarray) -> None:
    """The constraints at sample k (every sample counts): the least margin (Phi - |z|)/Phi and the violations
    |z| >= Phi, of the compensated errors z the controller reports and of the raw errors of the true state (a
    compensation signal q can keep z = e - q inside Phi while e leaves it: the constraints are on the states)."""
    viol = False
    viol_raw = False
    for i in range(6):
        e2_raw = x[X_VX + i] - out[OUT_XI + i]  # x_{i,2}: the rates follow the channels' order
        for z, phi, raw in (
            (out[OUT_Z1 + i], out[OUT_PHI1 + i], False),
            (out[OUT_Z2 + i], out[OUT_PHI2 + i], False),
            (e[i], out[OUT_PHI1 + i], True),
            (e2_raw, out[OUT_PHI2 + i], True),
        ):
            if np.isfinite(phi):
                slot = R_MIN_MARGIN_RAW if raw else R_MIN_MARGIN
                d = phi - abs(z)
                if new_minimum_possible(d, phi, res[slot]):
                    margin = d / phi
                    if margin < res[slot]:
                        if margin < MARGIN_FLOOR and res[R_BLOWUP_K] < 0.0:  # a new minimum: the first below
                            res[R_BLOWUP_K] = k
                            res[R_BLOWUP_CH] = i
                            res[R_MARGIN_PRE] = res[R_MIN_MARGIN]
                            res[R_MARGIN_RAW_PRE] = res[R_MIN_MARGIN_RAW]
                        res[slot] = margin
                if not abs(z) < phi:
                    if raw:
                        viol_raw = True
                    if not viol:
                        viol = True
                        if res[R_FIRST_VIOL_K] < 0.0:
                            res[R_FIRST_VIOL_K] = k
                            res[R_VIOL_CH] = i
    if viol:
        res[R_VIOL] += 1.0
    if viol_raw:
        res[R_VIOL_RAW] += 1.0


@hot(forceinline=True)
def count_estimation(x: np.ndarray, meas: np.ndarray, res: np.ndarray) -> None:
    """The estimation error of the sample: (estimate - truth)^2 per state into ``R_EST_SSE``."""
    for j in range(N_STATE):
        d = meas[j] - x[j]
        res[R_EST_SSE + j] += d * d


@hot(forceinline=True)
def log_row(t: float, sample: tuple, f_cmd: np.ndarray, row: np.ndarray) -> None:
    """The log row of a sample (``L_*``): time, state, reference, the controller's outputs, the clipped commands,
    the state the controller was given; ``sample = (x, ref, out, meas)``."""
    x, ref, out, meas = sample
    row[L_T] = t
    for j in range(N_STATE):
        row[L_X + j] = x[j]
    for j in range(REF_SIZE):
        row[L_REF + j] = ref[j]
    for j in range(OUT_SIZE):
        row[L_OUT + j] = out[j]
    for j in range(4):
        row[L_F + j] = f_cmd[j]
    for j in range(N_STATE):
        row[L_EST + j] = meas[j]


@hot(forceinline=True)
def record_sample(
    k: int, t: float, sample: tuple, pp: np.ndarray, scratch: tuple, res: np.ndarray, row: np.ndarray
) -> bool:
    """The bookkeeping of sample k at time t, for any plant: ``sample = (x, ref, out, meas)`` the true state, the
    reference, the controller's outputs and the state it was given; clip the rotor commands to the limits of
    ``pp`` into ``f_cmd`` (:func:`clip_commands`), the tracking errors into ``e`` (``scratch = (f_cmd, e)``),
    the metrics, the constraints and the estimation error, and the log ``row`` (an empty one: no log). True means
    stop (a non-finite command; the status is set)."""
    x, ref, out, meas = sample
    f_cmd, e = scratch
    finite = clip_commands(k, out, pp, f_cmd, res)
    tracking_errors(x, ref, out, e)
    count_errors(k, e, res)
    check_constraints(k, x, out, e, res)
    count_estimation(x, meas, res)
    if row.shape[0] > 0:
        log_row(t, sample, f_cmd, row)
    res[R_SAMPLES] = k + 1
    if not finite:
        res[R_STATUS] = STATUS_DIVERGED
        res[R_STATUS_K] = k
        res[R_WHY] = WHY_NONFINITE
        return True
    return False


@hot(inline="always")
def check_divergence(k: int, x: np.ndarray, box: float, res: np.ndarray) -> bool:
    """After the plant has advanced from sample k: a non-finite state, a tilt |phi| or |theta| >= 90 degrees
    or the position outside the box sets the status (at sample k + 1). True means stop."""
    why = WHY_NONE
    ch = -1
    for j in range(N_STATE):
        if not np.isfinite(x[j]):
            why = WHY_NONFINITE
            if ch < 0:
                ch = j
    half_pi = 0.5 * np.pi
    if why == WHY_NONE and (abs(x[X_PHI]) >= half_pi or abs(x[X_THETA]) >= half_pi):
        why = WHY_TILT
        ch = X_PHI if abs(x[X_PHI]) >= half_pi else X_THETA
    if why == WHY_NONE and (abs(x[X_X]) > box or abs(x[X_Y]) > box or abs(x[X_Z]) > box):
        why = WHY_BOX
        ch = X_X if abs(x[X_X]) > box else (X_Y if abs(x[X_Y]) > box else X_Z)
    if why != WHY_NONE:
        res[R_STATUS] = STATUS_DIVERGED
        res[R_STATUS_K] = k + 1  # the state at t_{k+1} is the bad one
        res[R_WHY] = why
        res[R_DIV_CH] = ch
        return True
    return False


@hot(forceinline=True)
def finish_sample(k: int, plant: tuple, run: tuple, scratch: tuple, res: np.ndarray, row: np.ndarray) -> bool:
    """Everything after the controller at sample k (``plant``, ``run`` and ``scratch`` as :func:`_fly` has
    them): the bookkeeping (:func:`record_sample`), then advance the plant over one control interval and check
    divergence (:func:`check_divergence`). True means stop."""
    pp, dp, x, f = plant
    n_sub, plant_dt, box = run[2], run[3], run[4]
    ref, out, meas, f_cmd, e, u, work, _, _ = scratch
    t = k * (plant_dt * n_sub)
    if record_sample(k, t, (x, ref, out, meas), pp, (f_cmd, e), res, row):
        return True
    advance_plant(t, x, f, f_cmd, pp, dp, (n_sub, plant_dt), (work, u))
    return check_divergence(k, x, box, res)


@hot(inline="always")
def book_link(cs: np.ndarray, book: np.ndarray) -> None:
    """After the controller's step: book what each quantizer slot sent this sample (control/common.py
    ``S_SENT``: 0 nothing, else +-(1 + its code)) into the engine's ``book`` (``BK_*``), its count and its
    level's bin, and clear the slot for the next sample."""
    for i in range(6):
        v = cs[S_SENT + i]
        if v != 0.0:
            cs[S_SENT + i] = 0.0
            book[BK_TX + i] += 1.0
            c = min(abs(v) - 1.0, float(HIST_HALF))
            b = HIST_HALF + int(c if v > 0.0 else -c)
            book[BK_HIST + i * HIST_BINS + b] += 1.0


def transmissions(res: np.ndarray) -> int:
    """The flight's transmissions (changes of any quantized value), from its summary: the sum of ``R_TX``."""
    return int(res[R_TX : R_TX + 6].sum())


@hot()
def begin_summary(cp: np.ndarray, res: np.ndarray) -> None:
    """Before the first sample: the metric window from the controller's common header (``H_FROM_K``), and the
    actuation figures' accumulators at its control step (``H_DT``)."""
    res[R_FROM_K] = cp[H_FROM_K]
    actuation.begin(cp[H_FROM_K], cp[H_DT], res, R_ACT)


@hot()
def end_summary(cp: np.ndarray, book: np.ndarray, res: np.ndarray) -> None:
    """After the flight: the link figures from the engine's bookkeeping (``BK_TX``, ``BK_HIST``, :func:`book_link`):
    transmissions, distinct levels and the entropy of the transmitted levels, per quantizer slot; and a flight that
    ended ``ok`` with violating samples is ``constraint_violated`` (every loop ends a flight here: the engine, the
    Python loop, the gym environment, the C step's loop)."""
    res[R_LINK] = 1.0 if cp[H_QON] != 0.0 else 0.0
    # without the quantizer the vehicle is sent the four commands U_1..U_4 as floats, whatever the placement
    res[R_LINK_CH] = 4.0 if (cp[H_QPLACE] == 1.0 or cp[H_QON] == 0.0) else 6.0
    for i in range(6):
        n = book[BK_TX + i]
        res[R_TX + i] = n
        levels = 0.0
        h = 0.0
        if n > 0.0:
            o = BK_HIST + i * HIST_BINS
            for b in range(HIST_BINS):
                c = book[o + b]
                if c > 0.0:
                    levels += 1.0
                    p = c / n
                    h -= p * np.log2(p)
        res[R_LEVELS + i] = levels
        res[R_ENTROPY + i] = max(h, 0.0)
    if res[R_STATUS] == STATUS_OK and res[R_VIOL] > 0.0:
        res[R_STATUS] = STATUS_VIOLATED


def new_summary() -> np.ndarray:
    """A fresh summary vector (``R_*``)."""
    res = np.zeros(R_SIZE)
    res[R_STATUS_K] = -1.0
    res[R_FIRST_VIOL_K] = -1.0
    res[R_VIOL_CH] = -1.0
    res[R_MIN_MARGIN] = np.inf
    res[R_MIN_MARGIN_RAW] = np.inf
    res[R_SAT_K] = -1.0
    res[R_SAT_ROTOR] = -1.0
    res[R_DIV_CH] = -1.0
    res[R_BLOWUP_K] = -1.0
    res[R_BLOWUP_CH] = -1.0
    res[R_MARGIN_PRE] = np.inf
    res[R_MARGIN_RAW_PRE] = np.inf
    return res


def _step(t: float, meas: np.ndarray, ref: np.ndarray, cp: np.ndarray, cs: np.ndarray, out: np.ndarray) -> None:
    """The placeholder of the controller's step in :func:`_fly`; each engine binds a controller's own."""
    raise NotImplementedError("bind a controller's step with closed_loop(cid)")


def _fly(
    ctrl: tuple, plant: tuple, run: tuple, log: np.ndarray, res: np.ndarray, scratch: tuple, span: tuple
) -> bool:
    """The loop over control samples ``span = (k0, k1)`` of a flight with the controller bound to ``_step`` (see
    :func:`_closed_loop` for the arguments; ``scratch`` its work arrays, kept from one span to the next), the log
    row of sample k into ``log[k - k0]`` (a 0-row ``log``: none). The first span (k0 = 0) seeds the sensor and
    begins the summary; :func:`_closed_loop` ends it after the last. True: the flight stopped (its status is set).
    Compiled without reference counting (blfquad/compiled.py): it allocates nothing."""
    cp, cs = ctrl
    pp, dp, x, f = plant
    rp, n_ctrl, n_sub, plant_dt, box = run
    ref, out, meas, f_cmd, e, u, work, dummy, book = scratch
    k0, k1 = span
    h = plant_dt * n_sub
    do_log = log.shape[0] > 0
    sp = pp[P_SENS : P_SENS + SP_SIZE]
    if k0 == 0:
        seed_sensor(sp)
        begin_summary(cp, res)
    for k in range(k0, min(k1, n_ctrl)):
        t = k * h
        reference(t, rp, ref)
        measure(k, t, h, x, meas, sp, f)
        _step(t, meas, ref, cp, cs, out)
        book_link(cs, book)
        row = log[k - k0] if do_log else dummy
        if finish_sample(k, plant, run, scratch, res, row):
            return True
    return False


def new_scratch() -> tuple:
    """The work arrays of a flight's loop (:func:`_fly`), once a flight (the last: the link's bookkeeping)."""
    return (
        np.empty(REF_SIZE),
        np.zeros(OUT_SIZE),
        np.empty(N_STATE),
        np.empty(4),
        np.empty(6),
        np.empty(4),
        np.empty((5, N_STATE)),
        np.empty(0),  # the log row of a flight without a log
        np.zeros(BK_SIZE),
    )


def _closed_loop(
    ctrl: tuple, plant: tuple, run: tuple, log: np.ndarray, res: np.ndarray, scratch: tuple, span: tuple
) -> bool:
    """Fly samples ``span = (k0, k1)`` of one vehicle with the controller bound to ``_fly`` (the body of every
    controller's engine, see :func:`closed_loop`), and end the summary once the flight is over: True then.
    ``ctrl = (cp, cs)`` the controller's parameters and state; ``plant = (pp, dp, x, f)`` the vehicle, the
    disturbance, the state and the auxiliary state (rotor forces, then the sensor's); ``run = (rp, n_ctrl, n_sub,
    plant_dt, box)`` the reference table, the samples, the RK4 steps per sample and their length, the box;
    ``scratch`` the loop's work arrays (:func:`new_scratch`, once a flight, kept from one span to the next).
    ``x``, ``f``, ``cs``, ``scratch`` and ``res`` (the summary, from :func:`new_summary`) are updated in place;
    ``log`` has L_SIZE columns and a row per sample of the span, or none. A flight is one span, ``(0, n_ctrl)``
    (:func:`run_closed_loop`, the batch kernels); ``blfquad run`` streams its log in several
    (simulation/streaming.py). :meth:`blfquad.simulation.build.Packed.args` makes the three tuples."""
    stopped = _fly(ctrl, plant, run, log, res, scratch, span)
    if stopped or span[1] >= run[1]:
        end_summary(ctrl[0], scratch[-1], res)
        return True
    return False


_new_scratch = njit(cache=True)(new_scratch)  # the same arrays, allocated in compiled code (the batch kernels)


def specialize(fn: types.FunctionType, name: str, **bindings: object) -> types.FunctionType:
    """A copy of the plain function ``fn`` named ``name`` whose globals are ``fn``'s with
    ``bindings`` replacing some: numba resolves a jitted function's globals at compile time, so the copy compiles
    with what is bound, and numba's cache (file names from the qualified name) keeps it apart from other copies."""
    scope = dict(fn.__globals__)
    scope.update(bindings)
    copy = types.FunctionType(fn.__code__, scope, name, fn.__defaults__, fn.__closure__)
    copy.__qualname__ = name
    copy.__doc__ = fn.__doc__
    copy.__annotations__ = dict(fn.__annotations__)
    return copy


def kernel_suffix(cid: int) -> str:
    """The part of a kernel's name that names controller ``cid`` (an identifier: ``fls-pid`` -> ``fls_pid``)."""
    return registry.SPECS[CONTROLLER_NAMES[cid]].ident


_ENGINES: dict[int, Callable] = {}
_ENGINES_LOCK = threading.Lock()


def closed_loop(cid: int) -> Callable:
    """The compiled engine of built-in controller ``cid``: ``run_closed_loop_<name>(ctrl, plant, run, log, res,
    scratch, span)``, :func:`_closed_loop` with that controller's step. Made once per process; it compiles on its
    first call, or loads from numba's cache."""
    with _ENGINES_LOCK:
        engine = _ENGINES.get(cid)
        if engine is None:
            spec = registry.SPECS[CONTROLLER_NAMES[cid]]
            # the loop counts references only if the controller's step does (a user's step may allocate)
            nrt = counts_references(spec.step)
            loop = njit(cache=spec.cache, error_model="numpy", _nrt=nrt)(
                specialize(_fly, f"fly_{spec.ident}", _step=spec.step)
            )
            body = specialize(_closed_loop, f"run_closed_loop_{spec.ident}", _fly=loop)
            engine = _ENGINES[cid] = njit(cache=spec.cache, error_model="numpy")(body)
        return engine


class _Announcer(event.Listener):
    """Prints ``text`` to stderr when numba starts compiling ``dispatcher`` (not when it loads it from cache)."""

    def __init__(self, dispatcher: object, text: str) -> None:
        self.dispatcher = dispatcher
        self.text = text
        self.said = False

    def on_start(self, ev: event.Event) -> None:
        if not self.said and ev.data.get("dispatcher") is self.dispatcher:
            self.said = True
            print(self.text, file=sys.stderr, flush=True)

    def on_end(self, ev: event.Event) -> None:
        pass


@contextlib.contextmanager
def announce_compile(dispatcher: object, what: str, seconds: float) -> Iterator[None]:
    """Within the block, the first compilation of ``dispatcher`` prints ``blfquad: compiling the <what> (first
    run only, about <seconds> s)`` to stderr. Numba raises its compile event only after a cache miss, so a cached
    (or already compiled) kernel prints nothing."""
    if getattr(dispatcher, "signatures", None):
        yield  # compiled in this process already
        return
    text = f"blfquad: compiling the {what} (first run only, about {seconds:.0f} s)"
    with event.install_listener("numba:compile", _Announcer(dispatcher, text)):
        yield


def run_closed_loop(cid: int, ctrl: tuple, plant: tuple, run: tuple, log: np.ndarray, res: np.ndarray) -> None:
    """Fly one vehicle, the whole flight, with built-in controller ``cid`` on its own engine (:func:`closed_loop`;
    see :func:`_closed_loop` for the arguments), saying so on stderr when the engine compiles."""
    engine = closed_loop(cid)
    name = CONTROLLER_NAMES[cid]
    with announce_compile(engine, f"{name} engine", COMPILE_S[name]):
        engine(ctrl, plant, run, log, res, new_scratch(), (0, int(run[1])))


@hot()
def _plant_steps(
    x: np.ndarray, f: np.ndarray, f_cmd: np.ndarray, n_ctrl: int, steps: tuple, pp: np.ndarray, dp: np.ndarray,
    scratch: tuple,
) -> None:
    """:func:`plant_loop`'s loop, without reference counting like the engines' (blfquad/compiled.py); ``steps``
    and ``scratch`` as :func:`~blfquad.plant.native.advance_plant` takes them."""
    n_sub, plant_dt = steps
    h = plant_dt * n_sub
    for k in range(n_ctrl):
        advance_plant(k * h, x, f, f_cmd, pp, dp, steps, scratch)


@njit(cache=True, error_model="numpy")
def plant_loop(
    x: np.ndarray, f: np.ndarray, n_ctrl: int, n_sub: int, plant_dt: float, pp: np.ndarray, dp: np.ndarray
) -> None:
    """The plant alone for n_ctrl control intervals with rotor forces held (the benchmark's floor)."""
    _plant_steps(x, f, f.copy(), n_ctrl, (n_sub, plant_dt), pp, dp, (np.empty((5, N_STATE)), np.empty(4)))
