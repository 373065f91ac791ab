"""The result of one flight: arrays, metrics, status; writes and loads result.json with its trajectory
(Parquet by default, CSV or npz; .mat)."""

from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import json
import os
import re
import shutil
import signal
import tempfile
import threading
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from blfquad.channels import ANGLE_AXES, AXES, POSITION_AXES
from blfquad.control import common as cm
from blfquad.simulation import engine as en
from blfquad.simulation import summary as sm


def log_columns() -> list[tuple[str, str]]:
    """(name, unit) of every column of the trajectory log, in order."""
    cols = [("t", "s")]
    cols += [(n, "m") for n in POSITION_AXES] + [(n, "rad") for n in ANGLE_AXES]
    cols += [(n, "m/s") for n in ("vx", "vy", "vz")] + [(n, "rad/s") for n in ("phi_dot", "theta_dot", "psi_dot")]
    cols += [(f"{n}_ref", "m") for n in ("x", "y", "z")] + [(f"{n}_ref", "m/s") for n in ("vx", "vy", "vz")]
    cols += [(f"{n}_ref", "m/s^2") for n in ("ax", "ay", "az")]
    cols += [("psi_ref", "rad"), ("psi_dot_ref", "rad/s"), ("psi_ddot_ref", "rad/s^2")]
    out = [("", "")] * cm.OUT_SIZE
    for j in range(4):
        out[cm.OUT_F + j] = (f"f{j + 1}_cmd", "N")
    out[cm.OUT_U : cm.OUT_U + 4] = [("U1", "m/s^2"), ("U2", "rad/s^2"), ("U3", "rad/s^2"), ("U4", "rad/s^2")]
    units = ["m/s^2"] * 3 + ["rad/s^2"] * 3
    zunits = ["m"] * 3 + ["rad"] * 3
    z2units = ["m/s"] * 3 + ["rad/s"] * 3
    for i in range(6):
        out[cm.OUT_URAW + i] = (f"u{i + 1}", units[i])
        out[cm.OUT_UQ + i] = (f"u{i + 1}_q", units[i])
        out[cm.OUT_Z1 + i] = (f"z1_{AXES[i]}", zunits[i])
        out[cm.OUT_Z2 + i] = (f"z2_{AXES[i]}", z2units[i])
        out[cm.OUT_PHI1 + i] = (f"Phi1_{AXES[i]}", zunits[i])
        out[cm.OUT_PHI2 + i] = (f"Phi2_{AXES[i]}", z2units[i])
        out[cm.OUT_XI + i] = (f"xi_{AXES[i]}", z2units[i])
    out[cm.OUT_ATT : cm.OUT_ATT + 4] = [
        ("phi_d", "rad"),
        ("theta_d", "rad"),
        ("phi_d_dot", "rad/s"),
        ("theta_d_dot", "rad/s"),
    ]
    cols += out
    cols += [(f"f{j + 1}_limited", "N") for j in range(4)]  # rotor commands after the rotor limits (lag input)
    state = cols[1 : 1 + 12]
    cols += [(f"{name}_est", unit) for name, unit in state]  # the state the controller was given
    assert len(cols) == en.L_SIZE
    return cols


def atomic_write(path: Path, data: bytes) -> None:
    """Write via a temporary file in the same folder and rename: never a half-written file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    mask = os.umask(0)
    os.umask(mask)
    os.fchmod(fd, 0o666 & ~mask)  # the usual mode of a new file, not mkstemp's 0o600
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


FORMATS = ("parquet", "csv", "npz")
TRAJECTORY_FILES = {f: f"trajectory.{f}" for f in FORMATS}
MAT_FILE = "trajectory.mat"
TMP_PREFIX = ".tmp-"
# zstd over byte-stream-split doubles, no dictionary (float signals rarely repeat): 60 s of flight, 60,000 x 83,
# in 0.15-0.3 s and 21 MB, where pyarrow's defaults take 1 s and 32 MB (benchmarks/bench_write.py)
PARQUET_OPTIONS: dict[str, Any] = {
    "compression": "zstd",
    "compression_level": 1,
    "use_dictionary": False,
    "use_byte_stream_split": True,
}


def trajectory_bytes(rows: np.ndarray, format: str) -> bytes | memoryview:
    """The trajectory file's content: ``rows`` (one per logged sample, columns :func:`log_columns`) as

    - ``parquet``: float64 columns named as :func:`log_columns`, each with its unit in the field metadata
      (``unit``) and all of them in the file metadata (``units``, JSON), zstd-compressed;
    - ``csv``: a header row ``name [unit]``, every value as Python's repr (exact);
    - ``npz``: one array per column (``np.load(f)["x"]``) and ``columns``, ``units`` (strings), uncompressed.
    """
    cols = log_columns()
    if format == "csv":
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow([f"{n} [{u}]" for n, u in cols])
        for row in rows:
            w.writerow([repr(float(v)) for v in row])
        return buf.getvalue().encode()
    signals = np.ascontiguousarray(rows.T, dtype=np.float64)  # one contiguous row per column
    if format == "parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        sink = pa.BufferOutputStream()
        pq.write_table(parquet_table(signals, parquet_schema()), sink, **PARQUET_OPTIONS)
        return memoryview(sink.getvalue())
    if format == "npz":
        buf = io.BytesIO()
        arrays = {n: signals[j] for j, (n, _) in enumerate(cols)}
        arrays["columns"] = np.array([n for n, _ in cols])
        arrays["units"] = np.array([u for _, u in cols])
        with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_STORED, allowZip64=True) as zf:
            for name, arr in arrays.items():
                entry = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))  # same bytes every time
                with zf.open(entry, "w", force_zip64=True) as fh:
                    np.lib.format.write_array(fh, arr, allow_pickle=False)
        return buf.getvalue()
    raise ValueError(f"format: one of {', '.join(FORMATS)}, got {format!r}")


def parquet_schema():  # -> pyarrow.Schema
    """The trajectory's Parquet schema: float64 columns named as :func:`log_columns`, each with its unit in the
    field metadata (``unit``) and all of them in the file metadata (``units``, JSON)."""
    import pyarrow as pa

    cols = log_columns()
    fields = [pa.field(n, pa.float64(), nullable=False, metadata={"unit": u}) for n, u in cols]
    return pa.schema(fields, metadata={"units": json.dumps(dict(cols))})


def parquet_table(signals: np.ndarray, schema):  # -> pyarrow.Table
    """``signals`` (one contiguous float64 row per column) as a table of ``schema``, each column straight from its
    buffer: ``pa.array()`` would import pandas (0.3 s) to check for a Series."""
    import pyarrow as pa

    arrays = [pa.Array.from_buffers(pa.float64(), s.size, [None, pa.py_buffer(s)]) for s in signals]
    return pa.Table.from_arrays(arrays, schema=schema)


def trajectory_mat(rows: np.ndarray) -> bytes:
    """trajectory.mat (MATLAB): one variable per column, ``units`` beside them."""
    import scipy.io

    buf = io.BytesIO()
    data: dict[str, Any] = {n: rows[:, j] for j, (n, _) in enumerate(log_columns())}
    data["units"] = np.array([u for _, u in log_columns()], dtype=object)
    scipy.io.savemat(buf, data, do_compression=True)
    return buf.getvalue()


def read_trajectory(data: bytes, format: str) -> np.ndarray:
    """The log array (columns :func:`log_columns`) of a trajectory file's content, any format, any version:
    columns are matched by name; one the file lacks is NaN, one this version does not log is dropped."""
    if format == "parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pq.read_table(pa.BufferReader(data))
        names = table.column_names
        signals = [table.column(j).to_numpy() for j in range(table.num_columns)]
        n = table.num_rows
    elif format == "npz":
        with np.load(io.BytesIO(data), allow_pickle=False) as f:
            names = [str(c) for c in f["columns"]]
            signals = [f[c] for c in names]
        n = signals[0].shape[0] if signals else 0
    elif format == "csv":
        head, _, body = data.decode("utf-8").partition("\n")
        names = [cell.split(" [", 1)[0] for cell in next(csv.reader([head]), [])]  # "x [m]" -> "x"
        if body.strip():
            values = np.loadtxt(io.StringIO(body), delimiter=",", ndmin=2)
        else:
            values = np.zeros((0, len(names)))
        signals = list(values.T)
        n = values.shape[0]
    else:
        raise ValueError(f"format: one of {', '.join(FORMATS)}, got {format!r}")
    log = np.full((n, en.L_SIZE), np.nan)
    index = {name: j for j, (name, _) in enumerate(log_columns())}
    for name, values in zip(names, signals, strict=True):
        if name in index:
            log[:, index[name]] = values
    return log


DOC_KEYS = frozenset(
    "version scenario controller seed duration_s plant_dt_s control_dt_s status status_time_s status_detail metrics "
    "divergence metrics_window constraints quantizer rotor_saturated_samples actuation estimation events samples "
    "trajectory wall_time_s config".split()
)  # result.json's own fields; any other is an ``extra`` (a backend's notes)


def _write_synced(path: Path, data: bytes | memoryview) -> None:
    with open(path, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())


def _fsync_folder(folder: Path) -> None:
    """Make the renames in ``folder`` durable (POSIX; a no-op where a folder cannot be opened)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _remove_abandoned_temp_folders(folder: Path) -> None:
    """Remove the ``.tmp-<pid>-*`` folders of writers that were killed outright (SIGKILL, power loss): those
    whose process is gone. POSIX only (elsewhere os.kill(pid, 0) is no probe)."""
    if os.name != "posix":
        return
    for entry in folder.glob(f"{TMP_PREFIX}*"):
        found = re.fullmatch(rf"{re.escape(TMP_PREFIX)}(\d+)-.*", entry.name)
        if not found or not entry.is_dir() or int(found.group(1)) == os.getpid():
            continue
        try:
            os.kill(int(found.group(1)), 0)
        except ProcessLookupError:
            shutil.rmtree(entry, ignore_errors=True)
        except OSError:
            pass  # alive (another user's) or unknowable: leave it


class _Signalled(BaseException):
    """SIGTERM during a write, turned into an exception so that the temporary folder is removed first."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


class _SignalGuard:
    """SIGINT and SIGTERM during :meth:`Result.write`, where their handlers are Python's defaults (main thread):
    while the files are encoded, they stop the write at once (KeyboardInterrupt; SIGTERM is delivered again once
    the temporary folder is gone, so the process still ends by it); inside :meth:`held` (the moves into place)
    they wait until the block is done."""

    def __init__(self) -> None:
        self.saved: dict[int, Any] = {}
        self.holding = False
        self.pending: int | None = None

    def __enter__(self) -> _SignalGuard:
        if threading.current_thread() is threading.main_thread():
            for signum, default in ((signal.SIGINT, signal.default_int_handler), (signal.SIGTERM, signal.SIG_DFL)):
                if signal.getsignal(signum) is default:
                    self.saved[signum] = default
                    signal.signal(signum, self._handle)
        return self

    def _handle(self, signum: int, frame: Any) -> None:
        if self.holding:
            self.pending = signum
            return
        self._stop(signum)

    @staticmethod
    def _stop(signum: int) -> None:
        if signum == signal.SIGINT:
            raise KeyboardInterrupt
        raise _Signalled(signum)

    @contextlib.contextmanager
    def held(self) -> Iterator[None]:
        self.holding = True
        try:
            yield
        finally:
            self.holding = False
        if self.pending is not None:
            self._stop(self.pending)

    def __exit__(self, kind, exc, tb) -> None:
        for signum, handler in self.saved.items():
            signal.signal(signum, handler)
        if isinstance(exc, _Signalled):
            os.kill(os.getpid(), exc.signum)  # the default action, now that the files are clean
            raise SystemExit(128 + exc.signum) from None


@dataclass
class Result:
    """One flight. ``log`` has one row per control sample (columns: :func:`log_columns`); one loaded from a
    trajectory written with ``log_every=N`` has every N-th (``log_every``)."""

    scenario: str
    controller: str
    config: dict
    summary: np.ndarray
    log: np.ndarray
    transmissions: int
    wall_time_s: float
    version: str
    extra: dict[str, Any] = field(default_factory=dict)
    log_every: int = 1  # control samples between two rows of ``log``
    stored_actuation: dict[str, Any] | None = None  # a loaded result.json's ``actuation`` (not in its summary)

    # ---- status, metrics, events: decoded from the summary vector (simulation/summary.py) -------------------
    @property
    def control_dt_s(self) -> float:
        return float(self.config["control_dt_s"])

    @property
    def status(self) -> str:
        return sm.status(self.summary)

    @property
    def status_time_s(self) -> float | None:
        return sm.status_time_s(self.summary, self.control_dt_s)

    @property
    def status_detail(self) -> str | None:
        return sm.status_detail(self.summary, self.extra.get("controller_error"))

    @property
    def metrics(self) -> dict[str, dict[str, float]]:
        """MVTE and RMSVTE per axis (Table 3): max |e| and sqrt(mean e^2) over the samples flown."""
        return sm.metrics(self.summary)

    @property
    def metrics_window(self) -> dict[str, Any]:
        """The samples :attr:`metrics` count (``metrics.from_s`` to the last sample flown) and what roll and pitch
        are measured against."""
        return sm.metrics_window(self.summary, self.control_dt_s)

    @property
    def link(self) -> dict[str, Any]:
        """The cost of communication from controller to vehicle (result.json's ``quantizer``, less
        ``transmissions``): per channel, bits per transmission and per second, against 32-bit floats."""
        trigger = (self.config.get("quantizer") or {}).get("trigger", "none")
        return sm.link(self.summary, self.control_dt_s, trigger)

    @property
    def constraints(self) -> dict[str, Any]:
        return sm.constraints(self.summary, self.control_dt_s)

    @property
    def actuation(self) -> dict[str, Any]:
        """What the rotors were asked to do: saturation, commands outside [0, f_max], the rotor commands' total
        variation rate, U_1's standard deviation and its share above 5 Hz, the control energy
        (simulation/actuation.py; result.json ``actuation``). A result.json written before these were counted
        gives ``{}``."""
        if self.stored_actuation is not None:
            return self.stored_actuation
        return sm.actuation(self.summary)

    @property
    def estimation(self) -> dict[str, float]:
        """The RMS error of the state the controller was given (the sensor's estimate) against the truth, per
        state (simulation/summary.py :func:`~blfquad.simulation.summary.estimation`; result.json ``estimation``)."""
        return sm.estimation(self.summary)

    @property
    def events(self) -> dict[str, Any]:
        """Limits hit and faults injected during the flight (beyond ``status``)."""
        ev: dict[str, Any] = {}
        limit = sm.rotor_limit(self.summary, self.control_dt_s)
        if limit is not None:
            ev["rotor_limit"] = limit
        plant = self.config.get("plant", {})
        if plant.get("rotor_fault_index", 0):
            ev["rotor_fault"] = {
                "rotor": plant["rotor_fault_index"],
                "time_s": plant["rotor_fault_time_s"],
                "effectiveness": plant["rotor_fault_effectiveness"],
            }
        return ev

    def log_index(self, name: str) -> int:
        """Index of a log column by name (see :func:`log_columns`)."""
        names = [c[0] for c in log_columns()]
        if name not in names:
            raise KeyError(f"no log column {name!r}; columns: {', '.join(names)}")
        return names.index(name)

    def column(self, name: str) -> np.ndarray:
        """One log column by name (see :func:`log_columns`)."""
        return self.log[: self.samples, self.log_index(name)]

    @property
    def samples(self) -> int:
        return sm.samples(self.summary)

    # ---- python-control's TimeResponseData conventions ----------------------------------------------------
    STATE_NAMES = ("x", "y", "z", "phi", "theta", "psi", "vx", "vy", "vz", "phi_dot", "theta_dot", "psi_dot")
    INPUT_NAMES = ("U1", "U2", "U3", "U4")
    REFERENCE_NAMES = ("x_ref", "y_ref", "z_ref", "psi_ref")

    @property
    def time(self) -> np.ndarray:
        """The sample times [s], one per control sample flown (shape ``(samples,)``)."""
        return self.column("t")

    @property
    def states(self) -> np.ndarray:
        """The true state at each sample, shape ``(12, samples)`` (python-control's layout: one row per
        state), rows in :attr:`STATE_NAMES` order (eq. 1's 12-vector: position, ZYX Euler angles, velocity,
        Euler-angle rates)."""
        return self._rows(self.STATE_NAMES)

    @property
    def inputs(self) -> np.ndarray:
        """The inputs U_1..U_4 of eq. 2 that the controller sent (after the quantizer and the thrust clamp),
        shape ``(4, samples)``."""
        return self._rows(self.INPUT_NAMES)

    @property
    def outputs(self) -> np.ndarray:
        """The tracked outputs x, y, z, psi, shape ``(4, samples)``; :attr:`references` are their references."""
        return self._rows(("x", "y", "z", "psi"))

    @property
    def references(self) -> np.ndarray:
        """The references of :attr:`outputs`, shape ``(4, samples)``."""
        return self._rows(self.REFERENCE_NAMES)

    def _rows(self, names: tuple[str, ...]) -> np.ndarray:
        idx = [self.log_index(n) for n in names]
        return np.ascontiguousarray(self.log[: self.samples, idx].T)

    def to_pandas(self):  # -> pandas.DataFrame
        """The whole log as a ``pandas.DataFrame`` indexed by time (pandas is optional: ImportError says how to
        get it). Column names as :func:`log_columns`; ``df.attrs["units"]`` maps each to its unit."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("Result.to_pandas needs pandas: pip install pandas") from None
        cols = log_columns()
        df = pd.DataFrame(self.log[: self.samples], columns=[c[0] for c in cols])
        df = df.set_index("t")
        df.attrs["units"] = {name: unit for name, unit in cols}
        df.attrs["controller"] = self.controller
        df.attrs["scenario"] = self.scenario
        return df

    def to_dict(self, trajectory: dict[str, Any] | None = None) -> dict[str, Any]:
        """The result.json document (schema: docs/result-schema.md); ``trajectory`` names the
        trajectory file written beside it (file, format, rows, log_every, sha256), None when there is none."""
        return {
            "version": self.version,
            "scenario": self.scenario,
            "controller": self.controller,
            "seed": self.config["seed"],
            "duration_s": self.config["duration_s"],
            "plant_dt_s": self.config.get("plant_dt_s"),  # None on RotorPy, which integrates on its own
            "control_dt_s": self.config["control_dt_s"],
            "status": self.status,
            "status_time_s": self.status_time_s,
            "status_detail": self.status_detail,
            "divergence": sm.divergence(self.summary, self.control_dt_s),
            "metrics": self.metrics,
            "metrics_window": self.metrics_window,
            "constraints": self.constraints,
            "quantizer": {"transmissions": int(self.transmissions), **self.link},
            "rotor_saturated_samples": sm.rotor_saturated_samples(self.summary),
            "actuation": self.actuation,
            "estimation": self.estimation,
            "events": self.events,
            "samples": self.samples,
            "trajectory": trajectory,
            "wall_time_s": self.wall_time_s,
            **self.extra,
            "config": self.config,
        }

    # ---- files ---------------------------------------------------------------------------------------------
    def trajectory_csv(self) -> bytes:
        """The trajectory as CSV (one header row ``name [unit]``, every value as Python's repr: exact)."""
        return trajectory_bytes(self.log[: self.samples], "csv")

    def write(
        self, out_dir: str | Path, mat: bool = False, format: str = "parquet", log_every: int = 1, streamed: Any = None
    ) -> list[Path]:
        """Write result.json and the trajectory (``trajectory.parquet``, ``.csv`` or ``.npz``; and trajectory.mat
        with ``mat=True``) into out_dir as one unit; returns their paths, result.json first. ``streamed``: the
        trajectory already written while flying (simulation/streaming.py ``Streamed``, a file in a temporary
        folder of out_dir with its ``trajectory`` block), moved into place instead of encoding ``log``.

        ``log_every=N`` keeps every N-th row of the log, the first one included (the metrics in result.json are
        the engine's, over every sample). Every file is written and fsynced in a temporary folder
        ``out_dir/.tmp-<pid>-*/``, then moved into place by ``os.replace``: the trajectory files first, then any
        trajectory file of an earlier write that this one does not replace (another format, a trajectory.mat not
        asked for, or any trajectory when the flight was not logged) is removed, and result.json comes last. So a
        new result.json never sits beside an old trajectory, whatever stops the process. SIGINT or SIGTERM while
        the files are encoded removes the temporary folder and leaves the old files; one that comes during the
        moves waits until they are done. result.json names its trajectory (``"trajectory"``: file, format, rows,
        log_every, sha256; null when the flight was not logged), so :meth:`load` knows which file belongs to it
        and refuses one that does not (an old result.json beside a new trajectory, when a write was killed
        between the two moves).
        """
        if format not in FORMATS:
            raise ValueError(f"format: one of {', '.join(FORMATS)}, got {format!r}")
        if isinstance(log_every, bool) or not isinstance(log_every, int | np.integer) or log_every < 1:
            raise ValueError(f"log_every: an integer >= 1, got {log_every!r}")
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        _remove_abandoned_temp_folders(out)
        if streamed is not None and (mat or format != streamed.info["format"] or log_every != 1):
            raise ValueError("streamed: a streamed trajectory is written as it was streamed (no mat, no log_every)")
        logged = self.log.shape[0] > 0 or streamed is not None
        names = ([TRAJECTORY_FILES[format]] if logged else []) + ([MAT_FILE] if mat and logged else [])
        with _SignalGuard() as guard:
            tmp = Path(tempfile.mkdtemp(prefix=f"{TMP_PREFIX}{os.getpid()}-", dir=out))
            try:
                info = None
                if streamed is not None:
                    os.replace(streamed.path, tmp / names[0])
                    info = dict(streamed.info)
                elif logged:
                    rows = self.log[: self.samples : int(log_every)]
                    data = trajectory_bytes(rows, format)
                    _write_synced(tmp / names[0], data)
                    info = {
                        "file": names[0],
                        "format": format,
                        "rows": int(rows.shape[0]),
                        "log_every": self.log_every * int(log_every),
                        "sha256": hashlib.sha256(data).hexdigest(),
                    }
                    del data
                    if mat:
                        _write_synced(tmp / MAT_FILE, trajectory_mat(rows))
                _write_synced(tmp / "result.json", (json.dumps(self.to_dict(info), indent=2) + "\n").encode())
                with guard.held():  # the moves: a signal now waits until result.json is in place
                    for name in names:
                        os.replace(tmp / name, out / name)
                    for name in (*TRAJECTORY_FILES.values(), MAT_FILE):
                        if name not in names:
                            (out / name).unlink(missing_ok=True)
                    os.replace(tmp / "result.json", out / "result.json")
                    _fsync_folder(out)
            finally:
                shutil.rmtree(tmp, ignore_errors=True)
        return [out / "result.json", *(out / n for n in names)]

    @classmethod
    def load(cls, directory: str | Path) -> Result:
        """The Result in a folder written by :meth:`write`: result.json and the trajectory it names (Parquet, CSV
        or npz), or a folder of an earlier version (result.json without ``"trajectory"``, beside trajectory.csv).

        ``log`` holds the rows written (every ``log_every``-th control sample); its columns are those of
        :func:`log_columns`, matched by name: one that the file lacks (a file of an earlier layout) is NaN, one
        that this version does not log is dropped. A trajectory whose sha256 is not the one result.json records
        raises ValueError. ``summary`` is rebuilt from result.json, so the status, metrics, constraints and events
        are those of the flight.
        """
        folder = Path(directory)
        doc = json.loads((folder / "result.json").read_text(encoding="utf-8"))
        log = np.zeros((0, en.L_SIZE))
        log_every = 1
        if "trajectory" in doc:
            info = doc["trajectory"]
            if info is not None:
                path = folder / info["file"]
                data = path.read_bytes()
                if "sha256" in info and hashlib.sha256(data).hexdigest() != info["sha256"]:
                    raise ValueError(
                        f"{path}: not the trajectory that {folder / 'result.json'} was written with (sha256 "
                        "differs): a write into this folder was stopped between its two files"
                    )
                log = read_trajectory(data, info["format"])
                log_every = int(info.get("log_every", 1))
        elif (folder / TRAJECTORY_FILES["csv"]).exists():  # written before result.json named its trajectory
            log = read_trajectory((folder / TRAJECTORY_FILES["csv"]).read_bytes(), "csv")
        extra = {k: v for k, v in doc.items() if k not in DOC_KEYS}
        return cls(
            scenario=doc["scenario"],
            controller=doc["controller"],
            config=doc["config"],
            summary=sm.summary_from_doc(doc),
            log=log,
            transmissions=int(doc["quantizer"]["transmissions"]),
            wall_time_s=float(doc["wall_time_s"]),
            version=doc["version"],
            extra=extra,
            log_every=log_every,
            stored_actuation=doc.get("actuation", {}),
        )

    def plot(self, path: str | Path | None = None):
        """A quick overview figure (tracking, errors against the boundaries, inputs); returns the Figure."""
        from blfquad.analysis.figures import overview

        return overview(self, path)
