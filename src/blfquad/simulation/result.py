"""The result of one flight: arrays, metrics, status; writes result.json, trajectory.csv and .mat."""

from __future__ import annotations

import csv
import io
import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from blfquad.control import common as cm
from blfquad.simulation import engine as en

AXES = ("x", "y", "z", "phi", "theta", "psi")
STATUS_NAMES = {en.STATUS_OK: "ok", en.STATUS_DIVERGED: "diverged", en.STATUS_VIOLATED: "constraint_violated"}
WHY_NAMES = {
    en.WHY_NONE: None,
    en.WHY_NONFINITE: "non-finite state or command",
    en.WHY_TILT: "tilt beyond 90 degrees",
    en.WHY_BOX: "left the box",
}


def log_columns() -> list[tuple[str, str]]:
    """(name, unit) of every column of the trajectory log, in order."""
    cols = [("t", "s")]
    cols += [(n, "m") for n in ("x", "y", "z")] + [(n, "rad") for n in ("phi", "theta", "psi")]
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


@dataclass
class Result:
    """One flight. ``log`` has one row per control sample (columns: :func:`log_columns`)."""

    scenario: str
    controller: str
    config: dict
    summary: np.ndarray
    log: np.ndarray
    transmissions: int
    wall_time_s: float
    version: str
    extra: dict[str, Any] = field(default_factory=dict)

    # ---- status --------------------------------------------------------------------------------------------
    @property
    def control_dt_s(self) -> float:
        return float(self.config["control_dt_s"])

    @property
    def status(self) -> str:
        return STATUS_NAMES[int(self.summary[en.R_STATUS])]

    @property
    def status_time_s(self) -> float | None:
        s = int(self.summary[en.R_STATUS])
        if s == en.STATUS_DIVERGED:
            return round(float(self.summary[en.R_STATUS_K]) * self.control_dt_s, 9)
        if s == en.STATUS_VIOLATED:
            return round(float(self.summary[en.R_FIRST_VIOL_K]) * self.control_dt_s, 9)
        return None

    @property
    def status_detail(self) -> str | None:
        s = int(self.summary[en.R_STATUS])
        if s == en.STATUS_DIVERGED:
            return WHY_NAMES[int(self.summary[en.R_WHY])]
        if s == en.STATUS_VIOLATED:
            return f"|z| >= Phi on channel {AXES[int(self.summary[en.R_VIOL_CH])]}"
        return None

    # ---- metrics -------------------------------------------------------------------------------------------
    @property
    def metrics(self) -> dict[str, dict[str, float]]:
        """MVTE and RMSVTE per axis (Table 3): max |e| and sqrt(mean e^2) over the samples flown."""
        n = max(float(self.summary[en.R_SAMPLES]), 1.0)
        out = {}
        for i, a in enumerate(AXES):
            out[a] = {
                "mvte": float(self.summary[en.R_MAXE + i]),
                "rmsvte": float(np.sqrt(self.summary[en.R_SSE + i] / n)),
            }
        return out

    @property
    def constraints(self) -> dict[str, Any]:
        first = self.summary[en.R_FIRST_VIOL_K]
        margin = float(self.summary[en.R_MIN_MARGIN])
        raw = float(self.summary[en.R_MIN_MARGIN_RAW])
        return {
            "violations": int(self.summary[en.R_VIOL]),
            "violations_raw": int(self.summary[en.R_VIOL_RAW]),
            "min_margin": margin if np.isfinite(margin) else None,
            "min_margin_raw": raw if np.isfinite(raw) else None,
            "first_violation_time_s": None if first < 0 else round(float(first) * self.control_dt_s, 9),
            "first_violation_channel": None if first < 0 else AXES[int(self.summary[en.R_VIOL_CH])],
        }

    @property
    def events(self) -> dict[str, Any]:
        """Limits hit and faults injected during the flight (beyond ``status``)."""
        ev: dict[str, Any] = {}
        sat_k = self.summary[en.R_SAT_K]
        if sat_k >= 0:
            ev["rotor_limit"] = {
                "samples": int(self.summary[en.R_SAT]),
                "first_time_s": round(float(sat_k) * self.control_dt_s, 9),
                "first_rotor": int(self.summary[en.R_SAT_ROTOR]) + 1,
            }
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
        return int(self.summary[en.R_SAMPLES])

    def to_dict(self) -> dict[str, Any]:
        """The result.json document (design.md schema, plus a few extra fields)."""
        return {
            "version": self.version,
            "scenario": self.scenario,
            "controller": self.controller,
            "seed": self.config["seed"],
            "duration_s": self.config["duration_s"],
            "plant_dt_s": self.config["plant_dt_s"],
            "control_dt_s": self.config["control_dt_s"],
            "status": self.status,
            "status_time_s": self.status_time_s,
            "status_detail": self.status_detail,
            "metrics": self.metrics,
            "constraints": self.constraints,
            "quantizer": {"transmissions": int(self.transmissions)},
            "rotor_saturated_samples": int(self.summary[en.R_SAT]),
            "events": self.events,
            "samples": self.samples,
            "wall_time_s": self.wall_time_s,
            **self.extra,
            "config": self.config,
        }

    # ---- files ---------------------------------------------------------------------------------------------
    def trajectory_csv(self) -> bytes:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow([f"{n} [{u}]" for n, u in log_columns()])
        for row in self.log[: self.samples]:
            w.writerow([repr(float(v)) for v in row])
        return buf.getvalue().encode()

    def write(self, out_dir: str | Path, mat: bool = False) -> list[Path]:
        """Write result.json and trajectory.csv (and trajectory.mat) atomically into out_dir."""
        out = Path(out_dir)
        paths = [out / "result.json", out / "trajectory.csv"]
        atomic_write(paths[0], (json.dumps(self.to_dict(), indent=2) + "\n").encode())
        if self.log.shape[0]:
            atomic_write(paths[1], self.trajectory_csv())
        else:
            paths.pop()
        if mat and self.log.shape[0]:
            import scipy.io

            buf = io.BytesIO()
            data = {n: self.log[: self.samples, j] for j, (n, _) in enumerate(log_columns())}
            data["units"] = np.array([u for _, u in log_columns()], dtype=object)
            scipy.io.savemat(buf, data, do_compression=True)
            paths.append(out / "trajectory.mat")
            atomic_write(paths[-1], buf.getvalue())
        return paths

    def plot(self, path: str | Path | None = None):
        """A quick overview figure (tracking, errors against the boundaries, inputs); returns the Figure."""
        from blfquad.analysis.figures import overview

        return overview(self, path)
