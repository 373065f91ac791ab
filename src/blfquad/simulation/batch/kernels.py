"""The compiled chunk kernels: a chunk of runs flown by one call (numba ``prange`` over runs, each the engine of
the batch's controller, :func:`blfquad.simulation.engine.closed_loop`), compiled and cached per controller; and
``--keep-trajectories``, each run through the same engine with its full log, written as a Result."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from pathlib import Path

import numba
import numpy as np
from numba import njit, prange

from blfquad.control import registry
from blfquad.simulation import engine as en
from blfquad.simulation.batch.drawing import RunBuilder
from blfquad.simulation.batch.packing import Chunk
from blfquad.simulation.runner import assemble, resolved_config

_FLY_LOCK = threading.Lock()  # one compiled chunk at a time per process (Dask workers may run tasks in threads)


def _run_loop(*args: object) -> None:
    """The placeholder of a controller's engine in :func:`_fly_chunk` (bound per controller)."""
    raise NotImplementedError("bind a controller's engine with chunk_kernel(cid)")


def _fly_chunk(ctrl: tuple, plant: tuple, run: tuple, res: np.ndarray) -> None:
    """Fly every run (row) of the stacked arrays, in parallel over runs, with the engine bound to ``_run_loop``
    (:func:`chunk_kernel`): ``ctrl = (cp, cs)``, ``plant = (pp, dp, x0, f0)``, ``run = (rp, n_ctrl, n_sub,
    plant_dt, box)``, one row (or entry) per run, as engine._closed_loop takes them for one; summaries into
    ``res`` (n, R_SIZE), controller states (with the transmission counts) into ``cs``. No log."""
    # by index, not by tuple unpacking: numba 0.68 loses a parfor's row writes (cs[i] = s) into an array that
    # was unpacked from a tuple argument (tests/test_engines.py checks the states come back)
    cp, cs = ctrl[0], ctrl[1]
    pp, dp, x0, f0 = plant[0], plant[1], plant[2], plant[3]
    rp, n_ctrl, n_sub, plant_dt, box = run[0], run[1], run[2], run[3], run[4]
    log = np.zeros((0, en.L_SIZE))
    for i in prange(cp.shape[0]):
        # every per-run array is copied to this thread (and the mutable ones back): slices of a shared parent
        # would share its reference count, an atomic that the threads would fight over at every step
        x = x0[i].copy()
        f = f0[i].copy()
        s = cs[i].copy()
        r = res[i].copy()
        c, p, d, q = cp[i].copy(), pp[i].copy(), dp[i].copy(), rp[i].copy()
        n = n_ctrl[i]  # the whole flight as one span; n * 0 is an int64 zero, so the span's type is Python's (k0, k1)
        _run_loop((c, s), (p, d, x, f), (q, n, n_sub[i], plant_dt[i], box[i]), log, r, en._new_scratch(), (n * 0, n))
        cs[i] = s
        res[i] = r


_KERNELS: dict[int, Callable] = {}
_KERNELS_LOCK = threading.Lock()


def chunk_kernel(cid: int) -> Callable:
    """The compiled chunk kernel of built-in controller ``cid``: ``fly_chunk_<name>``, :func:`_fly_chunk` calling
    that controller's engine (:func:`blfquad.simulation.engine.closed_loop`), cached by numba per controller."""
    with _KERNELS_LOCK:
        kernel = _KERNELS.get(cid)
        if kernel is None:
            body = en.specialize(_fly_chunk, f"fly_chunk_{en.kernel_suffix(cid)}", _run_loop=en.closed_loop(cid))
            cache = registry.SPECS[en.CONTROLLER_NAMES[cid]].cache  # a user's controller: not cached (its engine)
            kernel = _KERNELS[cid] = njit(parallel=True, cache=cache, nogil=True)(body)
        return kernel


def fly_chunk(cid: int, ctrl: tuple, plant: tuple, run: tuple, res: np.ndarray) -> None:
    """Fly a stacked chunk with built-in controller ``cid`` (:func:`_fly_chunk`), saying so on stderr when its
    kernel compiles."""
    kernel = chunk_kernel(cid)
    name = en.CONTROLLER_NAMES[cid]
    seconds = en.BATCH_COMPILE_S + (0 if en.closed_loop(cid).signatures else en.COMPILE_S[name])
    with en.announce_compile(kernel, f"{name} batch engine", seconds):
        kernel(ctrl, plant, run, res)


def fly(
    chunk: Chunk, workers: int | None = None, builder: RunBuilder | None = None, trajectories: Path | None = None
) -> None:
    """Fly a packed chunk in one compiled call on ``workers`` threads (default: all). With ``trajectories`` (a
    folder, and the chunk's ``builder``) every run is flown with its full log and written there instead."""
    t0 = time.perf_counter()
    if trajectories is not None:
        assert builder is not None
        _fly_logged(builder, chunk, trajectories)
        chunk.fly_s = time.perf_counter() - t0
        return
    with _FLY_LOCK:
        before = numba.get_num_threads()
        if workers is not None:
            numba.set_num_threads(min(workers, numba.config.NUMBA_NUM_THREADS))
        try:
            with numba.parallel_chunksize(1):  # dynamic scheduling: runs that diverge early end early
                ctrl, plant = (chunk.cp, chunk.cs), (chunk.pp, chunk.dp, chunk.x0, chunk.f0)
                run = (chunk.rp, chunk.n_ctrl, chunk.n_sub, chunk.plant_dt, chunk.box)
                fly_chunk(chunk.cid, ctrl, plant, run, chunk.res)
        finally:
            numba.set_num_threads(before)
    chunk.fly_s = time.perf_counter() - t0


def _fly_logged(builder: RunBuilder, chunk: Chunk, out_dir: Path) -> None:
    """``--keep-trajectories``: each run through the same engine call with its full log, then written to
    DIR/runs/NNNNNN/ (result.json, trajectory.parquet) and dropped, so memory holds one log at a time. Writing a
    trajectory costs far more than flying it, so this path is not parallel."""
    assert chunk.configs is not None
    width = max(6, len(str(builder.total - 1)))
    for i in range(chunk.indices.size):
        got = chunk.configs[i]
        if got is None or chunk.n_ctrl[i] == 0:
            continue
        n = int(chunk.n_ctrl[i])
        x, f = chunk.x0[i].copy(), chunk.f0[i].copy()
        s, r = chunk.cs[i].copy(), chunk.res[i].copy()
        c, p, d, q = chunk.cp[i].copy(), chunk.pp[i].copy(), chunk.dp[i].copy(), chunk.rp[i].copy()
        log = np.zeros((n, en.L_SIZE))
        sub, dt, box = int(chunk.n_sub[i]), float(chunk.plant_dt[i]), float(chunk.box[i])
        en.run_closed_loop(chunk.cid, (c, s), (p, d, x, f), (q, n, sub, dt, box), log, r)
        chunk.cs[i], chunk.res[i] = s, r
        cfg, gains = got
        conf = resolved_config(cfg, builder.controller, gains)
        res = assemble(cfg, builder.controller, conf, r.copy(), log, en.transmissions(r), float("nan"), {})
        res.write(out_dir / "runs" / str(int(chunk.indices[i])).zfill(width))


def compile_kernels(controller: str) -> float:
    """Compile (or load from the cache) the chunk kernel of ``controller`` with an empty chunk; returns the
    seconds it took."""
    t0 = time.perf_counter()
    e2, e1, ei = np.zeros((0, 1)), np.zeros(0), np.zeros(0, dtype=np.int64)
    fly_chunk(en.CONTROLLER_IDS[controller], (e2, e2), (e2, e2, e2, e2), (e2, ei, ei, e1, e1), np.zeros((0, en.R_SIZE)))
    return time.perf_counter() - t0
