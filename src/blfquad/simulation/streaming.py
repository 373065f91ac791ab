"""A logged flight streamed to Parquet in chunks, with bounded memory: the flight of ``blfquad run``.

The in-memory flight (runner.py :func:`~blfquad.simulation.runner.fly_resolved`) keeps one log row per control
sample (``engine.L_SIZE`` float64 columns: 456 MB for 600,000 samples), then transposes it and encodes the
whole Parquet file in memory (255 MB more). Here the controller's engine (:func:`engine.closed_loop
<blfquad.simulation.engine.closed_loop>`, which flies any other flight as one span) flies ``chunk`` samples at a
time into a reused buffer, the rows go to a pyarrow ``ParquetWriter`` (one row group a
chunk), and the file is hashed as it is written. Memory stays at one chunk buffer and the writer's row group,
whatever the duration; the engine writes its rows into a buffer that stays in the cache instead of first
touching fresh pages. The values are the in-memory flight's, bit for bit (the same compiled engine); the file has
the same columns, units, metadata and compression, in more row groups. Tried and not kept: encoding each chunk in
a writer thread while the next flies (benchmarks/bench_logged.py's figures in docs/performance.md).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from blfquad.scenarios.schema import Config
from blfquad.simulation import engine as en
from blfquad.simulation.result import (
    PARQUET_OPTIONS,
    TMP_PREFIX,
    TRAJECTORY_FILES,
    Result,
    parquet_schema,
    parquet_table,
)

CHUNK = 16384  # control samples a span (12.5 MB a buffer of float64 rows; benchmarks/bench_logged.py)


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
    """The trajectory's Parquet file, row group by row group: result.py's schema and options (those of
    :func:`~blfquad.simulation.result.trajectory_bytes`); rows from a chunk buffer."""

    def __init__(self, path: Path) -> None:
        import pyarrow.parquet as pq

        self.schema = parquet_schema()
        self.file = _HashingFile(path)
        self.writer = pq.ParquetWriter(self.file, self.schema, **PARQUET_OPTIONS)
        self.rows = 0

    def write(self, rows: np.ndarray) -> None:
        """Append ``rows`` (one per sample, :func:`~blfquad.simulation.result.log_columns`) as one row group."""
        self.writer.write_table(parquet_table(np.ascontiguousarray(rows.T), self.schema))  # a row per column
        self.rows += rows.shape[0]

    def close(self) -> str:
        """Finish the file (footer, fsync); its sha256."""
        self.writer.close()
        self.file.close()
        return self.file.sha.hexdigest()


def streamable(cfg: Config, controller: object, format: str, mat: bool) -> bool:
    """Whether ``blfquad run`` streams this flight (:func:`fly_streamed`): a registered controller on the native
    plant, written as Parquet without trajectory.mat (which needs the whole log)."""
    return isinstance(controller, str) and cfg.plant.backend == "native" and format == "parquet" and not mat


def fly_streamed(
    cfg: Config, controller: str, gains: Any, out_dir: Path, log_every: int = 1, chunk: int = CHUNK
) -> tuple[Result, Streamed]:
    """Fly ``cfg`` with registered ``controller`` (resolved, as runner.fly_resolved takes them) and stream its log,
    every ``log_every``-th sample, into a trajectory.parquet in a temporary folder of ``out_dir``, ``chunk``
    samples a span, each span's rows encoded before the next flies. Returns the :class:`Result` (its ``log``
    empty; ``wall_time_s`` the engine's time over the spans, the encoding not counted) and the
    :class:`Streamed` file for :meth:`Result.write`."""
    from blfquad.simulation.build import pack
    from blfquad.simulation.runner import assemble, resolved_config

    if chunk < 1:
        raise ValueError(f"chunk: an integer >= 1, got {chunk!r}")
    p = pack(cfg, controller, gains)
    engine = en.closed_loop(p.cid)
    x, f = p.x0.copy(), p.f0.copy()
    ctrl, plant, run = p.args(x, f)
    summary, scratch = en.new_summary(), en.new_scratch()
    out_dir.mkdir(parents=True, exist_ok=True)
    folder = Path(tempfile.mkdtemp(prefix=f"{TMP_PREFIX}{os.getpid()}-stream-", dir=out_dir))
    path = folder / TRAJECTORY_FILES["parquet"]
    try:
        sink = _ParquetSink(path)
        buffer = np.zeros((min(chunk, p.n_ctrl), en.L_SIZE))
        wall = 0.0
        name = en.CONTROLLER_NAMES[p.cid]
        for k0 in range(0, p.n_ctrl, chunk):
            with en.announce_compile(engine, f"{name} engine", en.COMPILE_S[name]):
                t0 = time.perf_counter()
                done = engine(ctrl, plant, run, buffer, summary, scratch, (k0, min(k0 + chunk, p.n_ctrl)))
                wall += time.perf_counter() - t0
            flown = int(summary[en.R_SAMPLES]) - k0
            first = (-k0) % log_every  # the first row of this span on the log_every grid
            rows = buffer[first:flown:log_every]
            if rows.shape[0]:
                sink.write(rows)
            if done:  # the last span, or the flight stopped: the engine has ended the summary
                break
        sha = sink.close()
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise
    info = {"file": path.name, "format": "parquet", "rows": sink.rows, "log_every": int(log_every), "sha256": sha}
    conf = resolved_config(cfg, controller, gains)
    res = assemble(cfg, controller, conf, summary, np.zeros((0, en.L_SIZE)), en.transmissions(summary), wall, {})
    return res, Streamed(path, info)
