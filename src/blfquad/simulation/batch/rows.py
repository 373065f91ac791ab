"""runs.csv: its columns, the rows of a flown chunk (the summary vector decoded by
:mod:`blfquad.simulation.summary`, as result.json decodes it), and what ``--resume`` needs: the runs already
there, the missing ones in chunks, and the final ordering by run index."""

from __future__ import annotations

import csv
import io
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from blfquad.scenarios.loader import ConfigError
from blfquad.simulation import engine as en
from blfquad.simulation import summary as sm
from blfquad.simulation.batch.packing import Chunk
from blfquad.simulation.batch.spec import VarySpec, _fmt_value
from blfquad.simulation.result import atomic_write

HEAD_COLUMNS = ("run", "seed")
TAIL_COLUMNS = ("status", "status_time_s", "status_detail", "divergence_channel", "samples", *sm.METRICS)


def header(vary: Sequence[VarySpec]) -> list[str]:
    """runs.csv columns."""
    return [*HEAD_COLUMNS, *(v.key for v in vary), *TAIL_COLUMNS]


def _cell(v: float | int | None) -> str:
    """A metric as a runs.csv cell: exact (Python's repr of a float), empty where result.json has null."""
    if v is None:
        return ""
    return str(v) if isinstance(v, int) else repr(float(v))


def chunk_rows(chunk: Chunk) -> list[list[str]]:
    """The runs.csv rows of a flown chunk."""
    transmissions = [en.transmissions(chunk.res[k]) for k in range(chunk.indices.size)]
    return run_rows(chunk.indices, chunk.seeds, chunk.values, chunk.errors, chunk.res, chunk.control_dt, transmissions)


def run_rows(
    indices: Sequence[int],
    seeds: Sequence[int],
    values: Sequence[Sequence[Any]],
    errors: Sequence[str | None],
    res: np.ndarray,
    control_dt: Sequence[float],
    transmissions: Sequence[int],
    details: Sequence[str | None] | None = None,
) -> list[list[str]]:
    """The runs.csv rows of flown runs: index, seed, the varied values, then status and metrics from each run's
    summary vector (an invalid run: its message, no metrics). ``details``: a controller's error per run."""
    rows = []
    for k in range(len(indices)):
        row = [str(int(indices[k])), str(seeds[k]), *(_fmt_value(v) for v in values[k])]
        err = errors[k]
        if err is not None:
            rows.append(row + ["invalid", "", err, "", "0"] + [""] * len(sm.METRICS))
            continue
        r, dt = res[k], float(control_dt[k])
        detail = sm.status_detail(r, details[k] if details is not None else None) or ""
        div = sm.divergence(r, dt)
        channel = div["channel"] if div else ""
        status = [sm.status(r), _cell(sm.status_time_s(r, dt)), detail, channel, str(sm.samples(r))]
        metrics = sm.metric_values(r, int(transmissions[k]), dt)
        rows.append(row + status + [_cell(v) for v in metrics.values()])
    return rows


def rows_text(rows: list[list[str]]) -> str:
    """CSV text of rows."""
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return buf.getvalue()


def scan_runs(path: Path, columns: list[str], total: int) -> tuple[np.ndarray, bool]:
    """(done mask over run indices, file was clean) of an existing runs.csv; refuses a foreign header.

    Rows that are cut short (a kill in mid-write), malformed, out of range or repeated are dropped (the file is
    rewritten without them), so their runs fly again."""
    done = np.zeros(total, dtype=bool)
    keep: list[str] = []
    clean = True
    with path.open(newline="") as fh:
        first = fh.readline()
        if next(csv.reader([first]), []) != columns:
            raise ConfigError(f"--resume: {path} has other columns than this batch (different --vary?)")
        for line in fh:
            fields = next(csv.reader([line]), [])
            ok = line.endswith("\n") and len(fields) == len(columns) and fields[0].isdigit()
            i = int(fields[0]) if ok else -1
            if ok and 0 <= i < total and not done[i]:
                done[i] = True
                keep.append(line)
            else:
                clean = False
    if not clean:
        atomic_write(path, (first + "".join(keep)).encode())
    return done, clean


def sort_runs(path: Path) -> None:
    """Order runs.csv by run index, in place and atomically, holding only offsets in memory."""
    offsets, runs = [], []
    with path.open("rb") as fh:
        head = fh.readline()
        pos = fh.tell()
        for line in fh:
            offsets.append(pos)
            runs.append(int(line.split(b",", 1)[0]))
            pos += len(line)
    run_arr = np.asarray(runs, dtype=np.int64)
    if run_arr.size < 2 or bool(np.all(np.diff(run_arr) > 0)):
        return
    off = np.asarray(offsets, dtype=np.int64)
    order = np.argsort(run_arr, kind="stable")
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as out, path.open("rb") as src:
            out.write(head)
            for k in order.tolist():
                src.seek(int(off[k]))
                out.write(src.readline())
            out.flush()
            os.fsync(out.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def missing_chunks(done: np.ndarray, chunk_size: int) -> list[np.ndarray]:
    """The missing run indices, in order, cut into chunks of at most chunk_size (never across a gap)."""
    missing = np.flatnonzero(~done)
    if missing.size == 0:
        return []
    breaks = np.flatnonzero(np.diff(missing) != 1) + 1
    out: list[np.ndarray] = []
    for seg in np.split(missing, breaks):
        out += [seg[k : k + chunk_size] for k in range(0, seg.size, chunk_size)]
    return out
