"""``blfquad batch``: Monte Carlo and grid studies of many flights, on all cores or on a Dask cluster.

A batch is a scenario (preset or TOML file, with ``--set`` overrides) flown by one built-in controller many
times. Each run takes the scenario with the ``--vary`` keys drawn from their specs:

``uniform:LOW:HIGH``  a float drawn uniformly in [LOW, HIGH);
``normal:MEAN:STD``   a float drawn from N(MEAN, STD^2);
``choice:A,B,C``      one of the TOML values, equally likely;
``[A, B, C]``         a grid: every value in turn. Several grid keys form their cartesian product (the last key
                      varies fastest); ``runs`` is then the number of repetitions of the whole grid, so a batch has
                      ``runs * grid_size`` runs, and run i flies grid point ``i % grid_size``.

A key is any config key (``blfquad list``), optionally with an element index for a list-valued key
(``initial.position[2]``); ``controller.K`` and ``controller.<flown controller>.K`` both vary gain K.

**Seeds.** Run i gets its own ``numpy.random.SeedSequence(seed, spawn_key=(i,))`` (the i-th child of
``SeedSequence(seed).spawn``): a 32-bit config ``seed`` from its state (the sensor noise generator's seed), and
a generator (its first child) for the draws, consumed in the order the keys were given. So run i's values
depend only on (seed, i, specs): not on the number of runs, the chunking or the worker count. Each row of
runs.csv can be flown again alone with ``blfquad run SCENARIO --set KEY=VALUE ... --seed SEED`` (an indexed key
as the whole list).

**Validation.** The base config is validated once (exactly as ``blfquad run`` does). Each spec is checked up
front, before anything flies: against the key's allowed range (the support of a uniform, every choice and grid
value, MEAN +/- 4 STD of a normal), so ``quantizer.rho=uniform:0.5:1.5`` is refused naming the key and the range,
and by validating the config at those values with the other keys at their base values. A rule that couples the
key with another key varied in the same table (say ``boundary.mu0 > boundary.mue`` with both varied) cannot be
judged up front: per run only the varied tables are validated again (a few microseconds), and a run whose draws
break such a rule (or fall in a normal's far tail) is not flown and gets status ``invalid`` with the message. A
varied key without effect is refused up front whatever its values (per run when what makes it act is varied too).
A start outside the controller's initial barriers (its preflight) is never refused up front: such a run is
``invalid``, so every controller flies the same draws. An invalid run's message begins with the varied keys and
their values (``at reference.period_s=4: ftaqc cannot start there: ...``).

**Speed.** Runs are validated and packed in Python (:func:`blfquad.simulation.build.pack`), stacked, and a
chunk of runs is flown by one compiled call (:func:`fly_chunk`: numba ``prange`` over runs, each the engine of the
batch's controller, :func:`blfquad.simulation.engine.closed_loop`; kernel and engine are compiled and cached per
controller); the next chunk is packed while the current one flies. Every run is independent, so the results are
bit-identical whatever the thread count or chunking. Runs of one chunk may differ in duration or time steps (they
are per-run arrays).

**Interruption.** Rows are appended to runs.csv and flushed after every chunk. On Ctrl-C (or a lost worker)
summary.json is written for the finished runs with status ``interrupted``; ``resume=True`` flies only the
missing run indices, after checking that the stored batch spec matches, and the final runs.csv is ordered by
run index, so the files equal those of an uninterrupted batch (apart from the timing fields).

The package, by job: :mod:`.spec` (the ``--vary`` grammar, :class:`BatchSpec`), :mod:`.drawing` (each run's
values and config), :mod:`.packing` (a chunk's stacked arrays), :mod:`.kernels` (the compiled chunk kernels),
:mod:`.rows` (runs.csv and resume), :mod:`.executors` (local threads or Dask); here, :func:`run_batch`, which
orchestrates them.
"""

from __future__ import annotations

import contextlib
import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numba
import numpy as np

from blfquad._version import __version__
from blfquad.analysis.batch_report import summarize, write_figure
from blfquad.scenarios.loader import ConfigError
from blfquad.simulation.batch.drawing import RunBuilder, make_spec
from blfquad.simulation.batch.executors import (
    ChunkResult,
    _dask_chunks,
    _local_chunks,
    check_run_options,
    check_scheduler,
    connect,
    run_chunk,
)
from blfquad.simulation.batch.kernels import _fly_chunk, _run_loop, chunk_kernel, compile_kernels, fly, fly_chunk
from blfquad.simulation.batch.packing import Chunk, pack_chunk
from blfquad.simulation.batch.processes import needs_processes, process_chunks
from blfquad.simulation.batch.rows import header, missing_chunks, rows_text, scan_runs, sort_runs
from blfquad.simulation.batch.spec import SPEC_FIELDS, BatchSpec, VarySpec, _fmt_value, parse_vary
from blfquad.simulation.result import atomic_write
from blfquad.simulation.summary import LOWER_IS_WORSE, METRICS

DEFAULT_CHUNK = 256  # runs per compiled call / per Dask task: 10^6 runs -> 3,907 tasks


class BatchInterrupted(Exception):
    """The batch stopped before every run finished (Ctrl-C, lost workers); the files hold what finished."""

    def __init__(self, summary: dict, reason: str) -> None:
        super().__init__(reason)
        self.summary = summary
        self.reason = reason


def run_batch(
    spec: BatchSpec,
    out_dir: str | Path,
    *,
    workers: int | None = None,
    scheduler: Any = None,
    resume: bool = False,
    keep_trajectories: bool = False,
    chunk_size: int = DEFAULT_CHUNK,
    progress: Callable[[int, int], None] | None = None,
    on_chunk: Callable[[int], None] | None = None,
    figure: bool = True,
) -> dict:
    """Fly a batch into ``out_dir`` (runs.csv, summary.json, distributions.png) and return the summary.

    ``workers``: numba threads (default all cores). ``scheduler``: a Dask scheduler address (or Client) to send
    the chunks to. ``progress(done, total)`` is called after every chunk, and so is ``on_chunk(done)`` (a test
    hook: raising KeyboardInterrupt there simulates Ctrl-C). Raises :class:`BatchInterrupted` when runs are
    missing at the end (the files then hold the finished runs, summary status ``interrupted``), ConfigError on
    bad input (including a --resume whose stored spec differs).
    """
    t_start = time.perf_counter()
    out = Path(out_dir)
    builder = RunBuilder.from_spec(spec)
    check_run_options(workers, chunk_size)
    if needs_processes(builder) and (scheduler is not None or keep_trajectories):
        what = "--scheduler" if scheduler is not None else "--keep-trajectories"
        raise ConfigError(
            f"{what}: not available for a batch flown in worker processes (a Python controller or the RotorPy "
            "plant); they fly on this machine's cores, unlogged"
        )
    client, own_client = connect(scheduler) if scheduler is not None else (None, False)
    try:
        options = _Options(client, workers, resume, keep_trajectories, chunk_size, progress, on_chunk, figure, t_start)
        return _run_batch(spec, builder, out, options)
    finally:
        if own_client:
            client.close()


@dataclass(frozen=True)
class _Options:
    """How :func:`run_batch` flies a batch: its keyword arguments (``scheduler`` the Dask client or None), and
    when it started."""

    scheduler: Any
    workers: int | None
    resume: bool
    keep_trajectories: bool
    chunk_size: int
    progress: Callable[[int, int], None] | None
    on_chunk: Callable[[int], None] | None
    figure: bool
    t_start: float


@dataclass
class _Progress:
    """What the flown chunks added up to: runs done, packing and flying seconds, why the batch stopped early."""

    n_done: int
    pack_s: float = 0.0
    fly_s: float = 0.0
    compile_s: float = 0.0
    interrupted: str | None = None


def _run_batch(spec: BatchSpec, builder: RunBuilder, out: Path, opts: _Options) -> dict:
    """run_batch's body, with the Dask client (or None) open: the files prepared (or resumed), the missing chunks
    flown and streamed to runs.csv, then summary.json and the figure."""
    csv_path, sum_path = out / "runs.csv", out / "summary.json"
    done, prior_wall = _prepare_files(spec, builder, out, opts.resume)
    state = _Progress(int(done.sum()))
    base_doc = {"status": "running", "batch": spec.record(), "runs": builder.total, "runs_done": state.n_done}
    atomic_write(sum_path, (json.dumps({**base_doc, "wall_time_s": prior_wall}, indent=2) + "\n").encode())
    chunks = missing_chunks(done, opts.chunk_size)
    failures: list[str] = []
    if opts.progress:
        opts.progress(state.n_done, builder.total)
    in_processes = needs_processes(builder)
    traj = out if opts.keep_trajectories else None
    source = _chunk_source(spec, builder, done, chunks, traj, opts, failures, in_processes)
    try:
        if opts.scheduler is None and chunks and not opts.keep_trajectories and not in_processes:
            # once, before the clock of the first chunk (also in wall_time_s)
            state.compile_s = compile_kernels(builder.controller)
        _stream(source, csv_path, builder.total, opts, state)
    except KeyboardInterrupt:
        state.interrupted = "interrupted (Ctrl-C)"
    wall = prior_wall + (time.perf_counter() - opts.t_start)
    complete = state.interrupted is None and not failures and state.n_done == builder.total
    if complete:
        sort_runs(csv_path)
    summary = _final_summary(spec, builder, csv_path, opts, state, wall, complete, in_processes)
    if failures:
        summary["failures"] = failures[:20]
    atomic_write(sum_path, (json.dumps(summary, indent=2) + "\n").encode())
    if opts.figure:
        write_figure(csv_path, out / "distributions.png", title=f"{spec.scenario} / {spec.controller}")
    if not complete:
        n_failed = len(failures)
        reason = state.interrupted or f"{n_failed} chunk(s) failed ({failures[0] if failures else 'runs missing'})"
        raise BatchInterrupted(summary, reason)
    return summary


def _prepare_files(spec: BatchSpec, builder: RunBuilder, out: Path, resume: bool) -> tuple[np.ndarray, float]:
    """(the runs already done, their wall time [s]): with ``resume``, those of runs.csv after checking that the
    stored batch is this one (ConfigError if not); else a fresh runs.csv with its header (refusing to overwrite
    an unfinished batch)."""
    columns = header(builder.vary)
    record = spec.record()
    csv_path, sum_path = out / "runs.csv", out / "summary.json"
    previous = _read_summary(sum_path)
    if resume and previous is not None and csv_path.exists():
        stored = previous.get("batch") or {}
        for name in SPEC_FIELDS:
            if stored.get(name) != record[name]:
                raise ConfigError(
                    f"--resume: {sum_path} was written by another batch ({name}: stored {stored.get(name)!r}, "
                    f"now {record[name]!r}); use another --out or drop --resume"
                )
        done, _ = scan_runs(csv_path, columns, builder.total)
        return done, float(previous.get("wall_time_s") or 0.0)
    if not resume and previous is not None and previous.get("status") != "complete" and csv_path.exists():
        raise ConfigError(
            f"--out {out}: holds an unfinished batch ({previous.get('runs_done', '?')} of "
            f"{previous.get('runs', '?')} runs); pass --resume to complete it, or choose another --out"
        )
    out.mkdir(parents=True, exist_ok=True)
    for stale in ("distributions.png",):
        (out / stale).unlink(missing_ok=True)
    atomic_write(csv_path, rows_text([columns]).encode())
    return np.zeros(builder.total, dtype=bool), 0.0


def _chunk_source(
    spec: BatchSpec,
    builder: RunBuilder,
    done: np.ndarray,
    chunks: list,
    traj: Path | None,
    opts: _Options,
    failures: list[str],
    in_processes: bool,
) -> Any:
    """The flown chunks as they finish (ChunkResult): from worker processes, this machine's threads or the Dask
    cluster (whose lost chunks go to ``failures``); ``traj`` the folder of the kept trajectories, or None."""
    if in_processes:
        _, source = process_chunks(spec, done, opts.chunk_size, opts.workers)
        return source
    if opts.scheduler is None:
        return _local_chunks(builder, chunks, opts.workers, traj)
    # run_chunk as this module holds it when the batch starts (a test may stand in for it)
    return _dask_chunks(run_chunk, spec, chunks, opts.workers, traj, opts.scheduler, failures)


def _stream(source: Any, csv_path: Path, total: int, opts: _Options, state: _Progress) -> None:
    """Append every finished chunk's rows to runs.csv (flushed and synced: what is there survives a crash) and
    add it up in ``state``; ``progress`` and ``on_chunk`` after each chunk."""
    with contextlib.closing(source), csv_path.open("a", newline="") as fh:
        for result in source:
            fh.write(result.text)
            fh.flush()
            os.fsync(fh.fileno())
            state.n_done += int(result.indices.size)
            state.pack_s += result.pack_s
            state.fly_s += result.fly_s
            if opts.progress:
                opts.progress(state.n_done, total)
            if opts.on_chunk:
                opts.on_chunk(state.n_done)


def _final_summary(
    spec: BatchSpec,
    builder: RunBuilder,
    csv_path: Path,
    opts: _Options,
    state: _Progress,
    wall: float,
    complete: bool,
    in_processes: bool,
) -> dict:
    """summary.json's document: the statistics of runs.csv, the wall time and how the batch was flown."""
    doc = summarize(csv_path, builder.total)
    return {
        "version": __version__,
        "status": "complete" if complete else "interrupted",
        **doc,
        "wall_time_s": wall,
        # the kernel's compile (or cache load), once before the first chunk, is inside wall_time_s: the rate of the
        # flights alone leaves it out, and the whole command's rate keeps it
        "compile_s": state.compile_s,
        "drone_steps_per_s": doc["drone_steps"] / (wall - state.compile_s) if wall > state.compile_s else None,
        "wall_drone_steps_per_s": doc["drone_steps"] / wall if wall > 0 else None,
        "execution": {
            "scheduler": None if opts.scheduler is None else _scheduler_name(opts.scheduler),
            "workers": opts.workers or (None if opts.scheduler is not None else numba.config.NUMBA_NUM_THREADS),
            "processes": in_processes,
            "chunk_size": opts.chunk_size,
            "compile_s": state.compile_s,
            "pack_s": state.pack_s,
            "fly_s": state.fly_s,
            "threading_layer": _threading_layer(),
        },
        "batch": spec.record(),
        "grid_size": builder.grid_size,
        "files": ["runs.csv", "summary.json"] + (["distributions.png"] if opts.figure else []),
    }


def _scheduler_name(scheduler: Any) -> str:
    try:
        return str(scheduler.scheduler.address)  # a distributed.Client
    except AttributeError:
        return str(scheduler)


def _threading_layer() -> str | None:
    try:
        return numba.threading_layer()
    except ValueError:  # nothing parallel ran in this process (Dask path)
        return None


def _read_summary(path: Path) -> dict | None:
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) and "batch" in doc else None


__all__ = [
    "LOWER_IS_WORSE",
    "METRICS",
    "BatchInterrupted",
    "BatchSpec",
    "Chunk",
    "ChunkResult",
    "RunBuilder",
    "VarySpec",
    "_fly_chunk",
    "_fmt_value",
    "_run_loop",
    "check_run_options",
    "check_scheduler",
    "chunk_kernel",
    "fly",
    "fly_chunk",
    "make_spec",
    "pack_chunk",
    "parse_vary",
    "run_batch",
    "run_chunk",
]
