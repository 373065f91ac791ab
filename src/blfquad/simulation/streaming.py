"""A logged flight streamed to Parquet in chunks, with bounded memory: the flight of ``blfquad run``.

The in-memory flight (runner.py :func:`~blfquad.simulation.runner.fly_resolved`) keeps one log row per control
sample (``engine.L_SIZE`` float64 columns: 456 MB for 600,000 samples), then transposes it and encodes the
whole Parquet file in memory (255 MB more). Here the engine flies ``chunk`` samples into a reused buffer, the
rows go to a pyarrow ``ParquetWriter`` (one row group a chunk), and the file is hashed as it is written; with
``overlap`` a writer thread encodes a chunk while the engine flies the next into a second buffer (not the
default: on this project's shared 2-core machine it cost the engine a quarter of its rate and saved no time of
the whole process, benchmarks/bench_logged.py). Memory stays at two chunk buffers and the
writer's row group, whatever the duration; the engine writes its rows into buffers that stay in the cache
instead of first touching fresh pages. The values are the in-memory flight's, bit for bit (the same engine
arithmetic: :func:`_fly_span` is :func:`engine._fly <blfquad.simulation.engine._fly>`'s loop over a span of
samples); the file has the same columns, units, metadata and compression, in more row groups.

**The span engine.** :func:`span_engine` compiles, per controller, :func:`_fly_span`: the samples k0 <= k < k1
of one flight, resumable (the first span seeds the sensor and begins the summary; the caller ends it with
:func:`engine.end_summary <blfquad.simulation.engine.end_summary>`). Its work arrays (:func:`new_scratch`) live
across the spans. It releases the GIL (``nogil``) so that a writer thread can encode meanwhile; the spans of
one flight run in one thread (numba's random generator, which the sensor draws from, is per thread).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit

from blfquad.control import registry
from blfquad.control.common import OUT_SIZE
from blfquad.plant.params import P_SENS
from blfquad.plant.sensing import SP_SIZE, measure, seed_sensor
from blfquad.scenarios.reference import reference
from blfquad.scenarios.schema import Config
from blfquad.simulation import engine as en
from blfquad.simulation.engine import begin_summary, book_link, finish_sample
from blfquad.simulation.result import PARQUET_OPTIONS, TMP_PREFIX, TRAJECTORY_FILES, Result, log_columns
from blfquad.vectors import N_STATE, REF_SIZE

CHUNK = 16384  # control samples a span (12.5 MB a buffer of float64 rows; benchmarks/bench_logged.py)


def _step(t: float, meas: np.ndarray, ref: np.ndarray, cp: np.ndarray, cs: np.ndarray, out: np.ndarray) -> None:
    """The placeholder of the controller's step in :func:`_fly_span`; each span engine binds a controller's own."""
    raise NotImplementedError("bind a controller's step with span_engine(cid)")


def _fly_span(ctrl: tuple, plant: tuple, run: tuple, log: np.ndarray, res: np.ndarray, scratch: tuple,
              span: tuple) -> bool:  # fmt: skip
    """Samples ``span = (k0, k1)`` of a flight (k < n_ctrl), the log row of sample k into ``log[k - k0]`` (a
    0-row ``log``: none): engine._fly's loop, the same statements in the same order. ``ctrl``, ``plant``, ``run``
    as engine._closed_loop takes them, ``scratch`` from :func:`new_scratch`, all kept from one span to the
    next. The first span (k0 = 0) seeds the sensor and begins the summary. True: the flight stopped (its status
    is set); the summary is ended by the caller (engine.end_summary)."""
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
    """The work arrays of a flight, as engine._closed_loop allocates them (the last: the link's bookkeeping)."""
    return (
        np.empty(REF_SIZE),
        np.zeros(OUT_SIZE),
        np.empty(N_STATE),
        np.empty(4),
        np.empty(6),
        np.empty(4),
        np.empty((5, N_STATE)),
        np.empty(0),
        np.zeros(en.BK_SIZE),
    )


_SPANS: dict[int, Callable] = {}
_SPANS_LOCK = threading.Lock()


def span_engine(cid: int) -> Callable:
    """The compiled span engine of built-in controller ``cid``: ``fly_span_<name>``, :func:`_fly_span` with that
    controller's step, cached by numba per controller, without the GIL."""
    with _SPANS_LOCK:
        engine = _SPANS.get(cid)
        if engine is None:
            spec = registry.SPECS[en.CONTROLLER_NAMES[cid]]
            nrt = en.counts_references(spec.step)
            body = en.specialize(_fly_span, f"fly_span_{spec.ident}", _step=spec.step)
            engine = _SPANS[cid] = njit(cache=spec.cache, error_model="numpy", nogil=True, _nrt=nrt)(body)
        return engine


class _HashingFile:
    """A binary file that hashes (sha256) what is written to it: the sink of the ParquetWriter."""

    def __init__(self, path: Path) -> None:
        self.fh = open(path, "wb")  # noqa: SIM115 (closed by close())
        self.sha = hashlib.sha256()
        self.closed = False

    def write(self, data: Any) -> int:
        view = memoryview(data)
        self.sha.update(view)
        return self.fh.write(view)

    def tell(self) -> int:
        return self.fh.tell()

    def flush(self) -> None:
        self.fh.flush()

    def writable(self) -> bool:
        return True

    def close(self) -> None:
        if not self.closed:
            self.fh.flush()
            os.fsync(self.fh.fileno())
            self.fh.close()
            self.closed = True


@dataclass
class Streamed:
    """A trajectory written by :func:`fly_streamed`: ``path`` in its own temporary folder of the output folder
    (``.tmp-<pid>-*``), ``info`` result.json's ``trajectory`` block. :meth:`Result.write` moves it into place."""

    path: Path
    info: dict[str, Any]

    def discard(self) -> None:
        """Remove the temporary folder (after the write moved the file out of it, or instead of a write)."""
        shutil.rmtree(self.path.parent, ignore_errors=True)


class _ParquetSink:
    """The trajectory's Parquet file, row group by row group: the schema of result.py's
    :func:`~blfquad.simulation.result.trajectory_bytes`, its options; rows from a chunk buffer."""

    def __init__(self, path: Path) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        self.pa = pa
        cols = log_columns()
        fields = [pa.field(n, pa.float64(), nullable=False, metadata={"unit": u}) for n, u in cols]
        self.schema = pa.schema(fields, metadata={"units": json.dumps(dict(cols))})
        self.file = _HashingFile(path)
        self.writer = pq.ParquetWriter(self.file, self.schema, **PARQUET_OPTIONS)
        self.rows = 0

    def write(self, rows: np.ndarray) -> None:
        """Append ``rows`` (one per sample, :func:`log_columns`) as one row group."""
        pa = self.pa
        signals = np.ascontiguousarray(rows.T)  # one contiguous row per column
        arrays = [pa.Array.from_buffers(pa.float64(), s.size, [None, pa.py_buffer(s)]) for s in signals]
        self.writer.write_table(pa.Table.from_arrays(arrays, schema=self.schema))
        self.rows += rows.shape[0]

    def close(self) -> str:
        """Finish the file (footer, fsync); its sha256."""
        self.writer.close()
        self.file.close()
        return self.file.sha.hexdigest()


WRITER_NICE = 10  # the writer thread's niceness (Linux): it encodes on a free core, else while the engine waits


def _yield_to_the_engine() -> None:
    """Lower the priority of the calling (writer) thread on Linux, where a thread has its own niceness: on a
    busy machine the engine's thread keeps its core and the encoding takes what is left (benchmarks/
    bench_logged.py); elsewhere nothing (setpriority would apply to the whole process)."""
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError):
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), WRITER_NICE)


def streamable(cfg: Config, controller: object, format: str, mat: bool) -> bool:
    """Whether ``blfquad run`` streams this flight (:func:`fly_streamed`): a registered controller on the native
    plant, written as Parquet without trajectory.mat (which needs the whole log)."""
    return isinstance(controller, str) and cfg.plant.backend == "native" and format == "parquet" and not mat


def fly_streamed(
    cfg: Config,
    controller: str,
    gains: Any,
    out_dir: Path,
    log_every: int = 1,
    chunk: int = CHUNK,
    overlap: bool = False,
) -> tuple[Result, Streamed]:
    """Fly ``cfg`` with registered ``controller`` (resolved, as runner.fly_resolved takes them) and stream its log,
    every ``log_every``-th sample, into a trajectory.parquet in a temporary folder of ``out_dir``, ``chunk``
    samples a span; ``overlap``: encode each span's rows in a writer thread while the next span flies (else in
    turn, one buffer). Returns the :class:`Result` (its ``log`` empty; ``wall_time_s`` the engine's time over the
    spans, the encoding not counted) and the :class:`Streamed` file for :meth:`Result.write`."""
    from blfquad.simulation.build import pack
    from blfquad.simulation.runner import assemble, resolved_config

    if chunk < 1:
        raise ValueError(f"chunk: an integer >= 1, got {chunk!r}")
    p = pack(cfg, controller, gains)
    engine = span_engine(p.cid)
    x, f = p.x0.copy(), p.f0.copy()
    ctrl, plant, run = p.args(x, f)
    summary, scratch = en.new_summary(), new_scratch()
    out_dir.mkdir(parents=True, exist_ok=True)
    folder = Path(tempfile.mkdtemp(prefix=f"{TMP_PREFIX}{os.getpid()}-stream-", dir=out_dir))
    path = folder / TRAJECTORY_FILES["parquet"]
    try:
        sink = _ParquetSink(path)
        buffers = [np.zeros((min(chunk, p.n_ctrl), en.L_SIZE)) for _ in range(2 if overlap else 1)]
        pending: list[Future | None] = [None, None]
        wall = 0.0
        name = en.CONTROLLER_NAMES[p.cid]
        with ThreadPoolExecutor(1, thread_name_prefix="blfquad-parquet", initializer=_yield_to_the_engine) as pool:
            for i, k0 in enumerate(range(0, p.n_ctrl, chunk)):
                b = i % len(buffers)
                if pending[b] is not None:
                    pending[b].result()  # its rows are written: the buffer is free
                span = (k0, min(k0 + chunk, p.n_ctrl))
                with en.announce_compile(engine, f"{name} span engine", en.COMPILE_S[name]):
                    t0 = time.perf_counter()
                    stopped = engine(ctrl, plant, run, buffers[b], summary, scratch, span)
                    wall += time.perf_counter() - t0
                flown = int(summary[en.R_SAMPLES]) - k0
                first = (-k0) % log_every  # the first row of this span on the log_every grid
                rows = buffers[b][first:flown:log_every]
                if rows.shape[0] and overlap:
                    pending[b] = pool.submit(sink.write, rows)
                elif rows.shape[0]:
                    sink.write(rows)
                if stopped:
                    break
            for fut in pending:
                if fut is not None:
                    fut.result()
        sha = sink.close()
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise
    en.end_summary(p.cp, scratch[-1], summary)
    info = {"file": path.name, "format": "parquet", "rows": sink.rows, "log_every": int(log_every), "sha256": sha}
    conf = resolved_config(cfg, controller, gains)
    res = assemble(cfg, controller, conf, summary, np.zeros((0, en.L_SIZE)), en.transmissions(summary), wall, {})
    return res, Streamed(path, info)
