"""The command-line contract of docs/cli.md, exercised as a user would: ``python -m blfquad ...`` in a fresh
process (real exit status, real stderr)."""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

SCHEMA = {
    "version": str, "scenario": str, "controller": str, "seed": int, "duration_s": float, "plant_dt_s": float,
    "control_dt_s": float, "status": str, "metrics": dict, "constraints": dict, "quantizer": dict,
    "wall_time_s": float, "config": dict,
}  # fmt: skip
AXES = ("x", "y", "z", "phi", "theta", "psi")
HEADER_CELL = re.compile(r"^[A-Za-z][A-Za-z0-9_]* \[[^\[\]]+\]$")


def blfquad(*args: str, cwd: Path, columns: int | None = None) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    env.pop("COLUMNS", None)
    if columns is not None:
        env["COLUMNS"] = str(columns)
    return subprocess.run(
        [sys.executable, "-m", "blfquad", *args], cwd=cwd, capture_output=True, text=True, timeout=120, env=env
    )


def check_result_json(doc: dict) -> None:
    for key, typ in SCHEMA.items():
        assert key in doc, key
        assert isinstance(doc[key], typ), (key, doc[key])
    assert "status_time_s" in doc
    assert set(doc["metrics"]) == set(AXES)
    for axis in AXES:
        m = doc["metrics"][axis]
        assert isinstance(m["mvte"], float) and math.isfinite(m["mvte"])
        assert isinstance(m["rmsvte"], float) and math.isfinite(m["rmsvte"])
    assert isinstance(doc["constraints"]["violations"], int)
    assert "min_margin" in doc["constraints"]
    assert isinstance(doc["quantizer"]["transmissions"], int)


@pytest.fixture(scope="module")
def short_run(tmp_path_factory) -> tuple[subprocess.CompletedProcess, Path]:
    cwd = tmp_path_factory.mktemp("cli")
    proc = blfquad(
        "run", "paper", "--controller", "pid", "--out", "out", "--set", "duration_s=3", "--seed", "3", cwd=cwd
    )
    return proc, cwd / "out"


def read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    with path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array(rows[1:], dtype=float)


# ---- blfquad run -----------------------------------------------------------------------------------------------
def test_run_exits_zero_and_writes_result_json_with_every_schema_field(short_run):
    proc, out = short_run
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stdout + proc.stderr
    doc = json.loads((out / "result.json").read_text())
    check_result_json(doc)
    assert doc["status"] == "ok" and doc["status_time_s"] is None
    assert doc["scenario"] == "paper" and doc["controller"] == "pid"
    assert doc["duration_s"] == 3.0 and doc["config"]["duration_s"] == 3.0
    assert doc["seed"] == 3 and doc["samples"] == 3000


def test_run_prints_a_summary_naming_status_and_metrics(short_run):
    proc, _ = short_run
    assert "MVTE" in proc.stdout and "RMSVTE" in proc.stdout and "status: ok" in proc.stdout
    assert "result.json" in proc.stdout


def test_run_writes_a_zstd_parquet_trajectory_with_units_and_one_row_per_control_sample(short_run):
    import pyarrow as pa
    import pyarrow.parquet as pq

    from blfquad.simulation.result import log_columns

    _, out = short_run
    path = out / "trajectory.parquet"
    assert not (out / "trajectory.csv").exists()
    schema = pq.read_schema(path)
    assert [(f.name, f.metadata) for f in schema] == [(n, {b"unit": u.encode()}) for n, u in log_columns()]
    assert all(f.type == pa.float64() for f in schema)
    meta = pq.ParquetFile(path).metadata
    groups, columns = range(meta.num_row_groups), range(meta.num_columns)
    codecs = {meta.row_group(g).column(j).compression for g in groups for j in columns}
    assert codecs == {"ZSTD"}
    table = pq.read_table(path)
    names = table.column_names
    assert len(set(names)) == len(names) == 95  # 83, then the 12 columns of the estimate (issue 22)
    assert {"t", "x", "y", "z", "phi", "theta", "psi", "x_ref", "f1_limited"} <= set(names)
    doc = json.loads((out / "result.json").read_text())
    n = round(doc["duration_s"] / doc["control_dt_s"])
    assert table.num_rows == n == 3000
    t = table.column("t").to_numpy()
    np.testing.assert_allclose(t, np.arange(n) * doc["control_dt_s"], atol=1e-12)
    np.testing.assert_allclose([table.column(c)[0].as_py() for c in ("x", "y", "z")], [0.0, 1.5, 2.0])
    sha = hashlib.sha256(path.read_bytes()).hexdigest()
    assert doc["trajectory"] == {"file": "trajectory.parquet", "format": "parquet", "rows": n, "log_every": 1,
                                 "sha256": sha}  # fmt: skip


def test_run_format_csv_writes_a_csv_with_units_in_the_header(tmp_path):
    proc = blfquad("run", "paper", "-c", "pid", "--out", "o", "--set", "duration_s=0.5", "--format", "csv",
                   cwd=tmp_path)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    out = tmp_path / "o"
    assert sorted(p.name for p in out.iterdir()) == ["result.json", "trajectory.csv"]
    header, data = read_csv(out / "trajectory.csv")
    bad = [h for h in header if not HEADER_CELL.match(h)]
    assert not bad, bad
    names = [h.split(" [")[0] for h in header]
    assert header[names.index("x")] == "x [m]" and header[names.index("t")] == "t [s]"
    assert data.shape == (500, 95)
    doc = json.loads((out / "result.json").read_text())
    assert doc["trajectory"]["file"] == "trajectory.csv" and doc["trajectory"]["format"] == "csv"


def test_run_log_every_decimates_the_trajectory_not_the_metrics(short_run, tmp_path):
    _, full = short_run
    flight = ("run", "paper", "--controller", "pid", "--set", "duration_s=3", "--seed", "3")  # short_run's
    proc = blfquad(*flight, "--out", "o", "--format", "npz", "--log-every", "7", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    out = tmp_path / "o"
    doc, ref = (json.loads((d / "result.json").read_text()) for d in (out, full))
    for key in ("metrics", "constraints", "quantizer", "samples", "status", "events"):
        assert doc[key] == ref[key], key
    assert doc["trajectory"]["log_every"] == 7 and doc["trajectory"]["rows"] == 429  # ceil(3000 / 7)
    with np.load(out / "trajectory.npz") as f:
        assert list(f["columns"][:4]) == ["t", "x", "y", "z"] and list(f["units"][:2]) == ["s", "m"]
        np.testing.assert_allclose(f["t"], np.arange(0, 3000, 7) * 1e-3, atol=1e-12)
        every = pq_column(full / "trajectory.parquet", "x")[::7]
        np.testing.assert_array_equal(f["x"], every)


def pq_column(path: Path, name: str) -> np.ndarray:
    import pyarrow.parquet as pq

    return pq.read_table(path, columns=[name]).column(name).to_numpy()


def test_run_reports_flight_time_and_total_time_separately(short_run):
    proc, _ = short_run
    found = re.search(r"flight (\d+\.\d+) s, total (\d+\.\d+) s \(writing files included\)", proc.stdout)
    assert found, proc.stdout
    assert float(found.group(2)) >= float(found.group(1))
    assert "wall time" not in proc.stdout


def test_run_strict_exits_1_when_the_status_is_not_ok_and_still_writes_the_files(tmp_path):
    args = ("run", "paper", "-c", "pid", "--set", "duration_s=0.5", "--set", "limits.box_m=1.0")  # starts outside
    proc = blfquad(*args, "--out", "strict", "--strict", cwd=tmp_path)
    assert proc.returncode == 1, (proc.stdout, proc.stderr)
    doc = json.loads((tmp_path / "strict" / "result.json").read_text())
    assert doc["status"] != "ok" and (tmp_path / "strict" / "trajectory.parquet").exists()
    assert f"status {doc['status']}" in proc.stderr and "--strict" in proc.stderr
    assert "Traceback" not in proc.stdout + proc.stderr
    plain = blfquad(*args, "--out", "plain", cwd=tmp_path)  # without --strict: the run finished, exit 0
    assert plain.returncode == 0, plain.stderr
    assert json.loads((tmp_path / "plain" / "result.json").read_text())["status"] == doc["status"]


def test_run_strict_exits_0_when_the_status_is_ok(tmp_path):
    proc = blfquad("run", "paper", "-c", "pid", "--set", "duration_s=0.2", "--out", "o", "--strict", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "o" / "result.json").read_text())["status"] == "ok"


def test_run_without_mat_writes_no_mat_file(short_run):
    _, out = short_run
    assert not (out / "trajectory.mat").exists()


def test_run_with_mat_writes_a_loadable_mat_with_the_trajectory_columns(tmp_path):
    import pyarrow.parquet as pq
    import scipy.io

    proc = blfquad("run", "paper", "-c", "pid", "--out", "o", "--set", "duration_s=0.5", "--mat", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    table = pq.read_table(tmp_path / "o" / "trajectory.parquet")
    mat = scipy.io.loadmat(tmp_path / "o" / "trajectory.mat")
    for name in table.column_names:
        assert name in mat, name
        np.testing.assert_array_equal(np.ravel(mat[name]), table.column(name).to_numpy())


def test_output_files_get_the_usual_permissions_of_new_files(short_run, tmp_path):
    _, out = short_run
    plain = tmp_path / "plain.txt"
    plain.write_text("x")
    assert (out / "result.json").stat().st_mode & 0o777 == plain.stat().st_mode & 0o777


def test_run_accepts_a_toml_file_and_set_overrides(tmp_path):
    (tmp_path / "short.toml").write_text('inherit = "paper"\nduration_s = 0.5\n[disturbance]\nkind = "none"\n')
    proc = blfquad("run", "short.toml", "-c", "pid", "--out", "o", "--set", "plant.mass=1.4", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((tmp_path / "o" / "result.json").read_text())
    assert doc["scenario"] == "short" and doc["duration_s"] == 0.5
    assert doc["config"]["plant"]["mass"] == 1.4 and doc["config"]["disturbance"]["kind"] == "none"


def test_full_length_paper_run_with_pid_finishes_ok(tmp_path):
    proc = blfquad("run", "paper", "--controller", "pid", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((tmp_path / "blfquad-out" / "run" / "result.json").read_text())  # the default --out
    check_result_json(doc)
    assert doc["status"] == "ok" and doc["duration_s"] == 60.0 and doc["samples"] == 60_000


# ---- blfquad list ----------------------------------------------------------------------------------------------
def test_list_exits_zero_and_names_presets_controllers_and_keys(tmp_path):
    proc = blfquad("list", cwd=tmp_path, columns=200)
    assert proc.returncode == 0, proc.stderr
    for word in (
        "paper",
        "paper-verbatim",
        "ftaqc",
        "pid",
        "plant.mass",
        "reference.period_s",
        "quantizer.rho",
        "controller.ftaqc.k1",
    ):
        assert word in proc.stdout, word


def config_keys() -> list[str]:
    """Every key `blfquad list` documents: the Config fields and each controller's gains, dotted."""
    from blfquad.control.registry import gains_models
    from blfquad.scenarios.schema import Config

    GAINS = gains_models()

    keys: list[str] = []

    def walk(model, prefix: str) -> None:
        for key, fld in model.model_fields.items():
            default = fld.get_default(call_default_factory=True)
            if getattr(fld.annotation, "model_fields", None) is not None and hasattr(default, "model_dump"):
                walk(type(default), f"{prefix}{key}.")
            else:
                keys.append(f"{prefix}{key}")

    walk(Config, "")
    for name, model in GAINS.items():
        walk(model, f"controller.{name}.")
    return keys


@pytest.mark.parametrize("columns", [80, 200])
def test_list_prints_every_key_whole(columns):
    from typer.testing import CliRunner

    from blfquad.cli import app

    res = CliRunner().invoke(app, ["list"], env={"COLUMNS": str(columns)})
    assert res.exit_code == 0, res.stderr
    words = set(res.stdout.split())
    cut = [k for k in config_keys() if k not in words]
    assert not cut, cut
    assert "sensor.position_latency_s" in words and "…" not in res.stdout


def test_list_says_its_defaults_are_the_schema_defaults_not_a_presets():
    from typer.testing import CliRunner

    from blfquad.cli import app

    res = CliRunner().invoke(app, ["list"], env={"COLUMNS": "200"})
    text = " ".join(res.stdout.split())  # the header, however the console wraps it
    header = text[text.index("config keys") : text.index("unit / meaning")]
    assert "schema defaults" in header and "paper" in header and "no preset" in header
    assert "Table 1" in header and "Table 2" in header and "blfquad show paper" in header


# ---- --version, --help -----------------------------------------------------------------------------------------
def test_version_prints_the_package_version_and_exits_0(tmp_path):
    import blfquad as pkg

    proc = blfquad("--version", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == f"blfquad {pkg.__version__}"


@pytest.mark.parametrize("command", ["run", "batch", "crosscheck"])
def test_controller_option_names_its_choices_in_help(command):
    from typer.testing import CliRunner

    from blfquad.cli import app
    from blfquad.control.registry import gains_models

    GAINS = gains_models()

    res = CliRunner().invoke(app, [command, "--help"], env={"COLUMNS": "250"})
    assert res.exit_code == 0, res.stderr
    line = next(line for line in res.stdout.splitlines() if "--controller" in line)
    for name in GAINS:
        assert re.search(rf"(?<![\w-]){re.escape(name)}(?![\w-])", line), (name, line)


# ---- bad input: exit 2, one line, no traceback -----------------------------------------------------------------
BAD = [
    (["run", "paper", "--set", "plant.mas=1.3"], "plant.mas"),
    (["run", "paper", "--set", "plant.mass=-1"], "plant.mass"),
    (["run", "paper", "--set", "reference.kind='spiral'"], "reference.kind"),
    (["run", "paper", "--set", "duration_s"], "duration_s"),
    (["run", "paper", "--set", "plant.mass=[1"], "[1"),
    (["run", "paper", "--set", "plant.mass=nan"], "plant.mass"),
    (["run", "paper", "--set", "control_dt_s=0.0015"], "control_dt_s"),
    (["run", "papr"], "papr"),
    (["run", "absent.toml"], "absent.toml"),
    (["run", "broken.toml"], "broken.toml"),
    (["run", "paper", "--controller", "nope"], "nope"),
    (["run", "paper", "--out", "a_file"], "a_file"),
    (["run", "paper", "--seed", "-1"], "--seed"),
    (["run", "paper", "--format", "hdf5"], "--format"),
    (["run", "paper", "--log-every", "0"], "--log-every"),
]
BAD_IDS = [
    "unknown-key", "bad-value", "bad-literal", "set-without-equals", "set-not-toml", "nan", "dt-not-multiple",
    "unknown-preset", "missing-file", "malformed-file", "unknown-controller", "out-is-a-file", "negative-seed",
    "unknown-format", "log-every-0",
]  # fmt: skip


def prepare_bad_inputs(folder: Path) -> None:
    (folder / "a_file").write_text("not a folder")
    (folder / "broken.toml").write_text("[plant\nmass = 1.2\n")


@pytest.mark.parametrize(("args", "culprit"), BAD, ids=BAD_IDS)
def test_bad_input_exits_2_with_one_line_naming_the_culprit(tmp_path, monkeypatch, args, culprit):
    """In-process (typer's CliRunner) for speed; the test below checks one case in a real process."""
    from typer.testing import CliRunner

    from blfquad.cli import app

    prepare_bad_inputs(tmp_path)
    monkeypatch.chdir(tmp_path)
    res = CliRunner().invoke(app, [*args, "--set", "duration_s=0.01"])  # short, should it wrongly run
    assert res.exit_code == 2, (res.stdout, res.stderr, res.exception)
    assert isinstance(res.exception, SystemExit)  # not an unexpected exception caught by the runner
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert culprit in lines[0] and lines[0].startswith("blfquad: error: ")
    assert "Traceback" not in res.stdout + res.stderr
    assert not (tmp_path / "a_file").is_dir() and not list(tmp_path.rglob("result.json"))


@pytest.mark.parametrize(("args", "culprit"), [BAD[0], BAD[11]], ids=[BAD_IDS[0], BAD_IDS[11]])
def test_bad_input_in_a_real_process_exits_2_with_one_stderr_line(tmp_path, args, culprit):
    prepare_bad_inputs(tmp_path)
    proc = blfquad(*args, "--set", "duration_s=0.01", cwd=tmp_path)
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert culprit in lines[0]
    assert "Traceback" not in proc.stdout + proc.stderr


USAGE = [
    (["run", "paper", "--mat", "true"], "--mat"),
    (["run", "--mat", "false", "paper"], "--mat"),
    (["run", "paper", "--strict", "yes"], "--strict"),
    (["batch", "paper", "--resume", "1"], "--resume"),
    (["run", "paper", "--seed", "abc"], "--seed"),
    (["run", "paper", "--log-every", "x"], "--log-every"),
    (["run", "paper", "--seed=abc"], "--seed"),
    (["batch", "paper", "--runs", "many"], "--runs"),
    (["run", "paper", "--bogus"], "--bogus"),
    (["run", "paper", "--seed"], "--seed"),
    (["run"], "scenario"),
    (["fly", "paper"], "fly"),
]
USAGE_IDS = [
    "flag-given-true", "flag-given-false", "strict-given-yes", "resume-given-1", "int-not-int", "log-every-not-int",
    "int-equals-not-int",
    "runs-not-int", "unknown-option", "option-without-value", "missing-scenario", "unknown-command",
]  # fmt: skip


@pytest.mark.parametrize(("args", "culprit"), USAGE, ids=USAGE_IDS)
def test_usage_error_exits_2_with_one_plain_line_naming_the_option(tmp_path, monkeypatch, args, culprit):
    from typer.testing import CliRunner

    from blfquad.cli import app

    monkeypatch.chdir(tmp_path)
    res = CliRunner().invoke(app, args)
    assert res.exit_code == 2, (res.stdout, res.stderr, res.exception)
    assert isinstance(res.exception, SystemExit)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("blfquad: error: ") and culprit in lines[0]
    assert not set("╭╮╰╯│─") & set(res.stderr) and "Usage:" not in res.stderr
    assert not list(tmp_path.iterdir())


def test_flag_given_a_value_names_the_flag_in_a_real_process(tmp_path):
    proc = blfquad("run", "paper", "--mat", "true", cwd=tmp_path)
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("blfquad: error: --mat: a flag, it takes no value (got 'true')")
    assert "╭" not in proc.stderr and "Traceback" not in proc.stderr and not proc.stdout.strip()


@pytest.mark.parametrize(
    ("option", "words"),
    [(["--workers", "0"], ["--workers", "between 1 and"]), (["--chunk-size", "0"], ["--chunk-size", ">= 1"])],
)
def test_batch_bad_option_exits_2_without_creating_the_output_folder(tmp_path, monkeypatch, option, words):
    from typer.testing import CliRunner

    from blfquad.cli import app

    monkeypatch.chdir(tmp_path)
    res = CliRunner().invoke(app, ["batch", "paper", "-c", "pid", "--runs", "2", "--out", "bo", *option])
    assert res.exit_code == 2, (res.stdout, res.stderr, res.exception)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and all(w in lines[0] for w in words), res.stderr
    assert not (tmp_path / "bo").exists()


# ---- blfquad show ----------------------------------------------------------------------------------------------
def show(*args: str) -> str:
    from typer.testing import CliRunner

    from blfquad.cli import app

    res = CliRunner().invoke(app, ["show", *args])
    assert res.exit_code == 0, (res.stdout, res.stderr, res.exception)
    return res.stdout


def assert_same_resolved_config(a, b) -> None:
    """Same Config, and the same resolved gains (result.json's ``config``) for every controller."""
    from blfquad.control.registry import SPECS as GAINS
    from blfquad.scenarios.loader import controller_gains
    from blfquad.simulation.runner import resolved_config

    assert a.model_dump(exclude={"controller"}) == b.model_dump(exclude={"controller"})
    for name in GAINS:
        ga, gb = controller_gains(a.controller, name), controller_gains(b.controller, name)
        assert resolved_config(a, name, ga) == resolved_config(b, name, gb), name


def test_show_paper_is_loadable_toml_with_every_key_and_every_controllers_gains():
    import tomllib

    from blfquad.control.registry import SPECS as GAINS

    text = show("paper")
    doc = tomllib.loads(text)
    assert doc["scenario"] == "paper" and doc["duration_s"] == 60.0 and doc["plant"]["backend"] == "native"
    # the keys the preset sets (follow_plant: a plain default, written)
    assert doc["nominal"] == {"motor_tau_s": 0.045, "sensing_delay_s": 0.005, "follow_plant": False}
    # what depends on another table when left out (the start, the vehicle keys whose meaning depends on the
    # backend and on nominal.follow_plant) and what has no effect is shown commented out, with its value
    lines = text.splitlines()
    assert "# position = [0.0, 1.5, 2.0]" in lines and lines.count("# mass = 1.2") == 2 and "mass" not in doc["plant"]
    assert "# velocity_cutoff_hz = 15.0" in lines and "sensor" in doc and doc["sensor"] == {"kind": "ideal"}
    assert set(doc["controller"]) == set(GAINS)
    assert doc["controller"]["ftaqc"]["filter_wn"] == [30.0] * 6  # the preset's value, not Table 2's 1 rad/s
    assert doc["controller"]["se3"]["kp_pos"] == [6.5, 6.5, 15.0]  # a default the preset does not write


@pytest.mark.parametrize("preset", ["paper", "paper-verbatim", "mocap", "hardware-tuned", "rotor-loss"])
def test_show_output_loads_back_to_the_same_resolved_config(preset, tmp_path):
    from blfquad.scenarios.loader import build_config

    path = tmp_path / "shown.toml"
    path.write_text(show(preset))
    assert_same_resolved_config(build_config(preset), build_config(str(path)))
    # and it is a fixed point: shown again, the same keys and values
    strip = [line for line in path.read_text().splitlines() if not line.startswith("#")]
    assert [line for line in show(str(path)).splitlines() if not line.startswith("#")] == strip


@pytest.mark.parametrize(
    "more",
    [
        ["plant.mass=1.4"],
        ["reference.radius_m=2", "reference.altitude_m=1"],
        ["sensor.kind='mocap'"],
        ["plant.mass=1.4", "nominal.follow_plant=true"],
        ['plant.backend="rotorpy"', 'plant.rotorpy_vehicle="hummingbird"'],
        ['reference.kind="hover"'],
    ],
)
def test_the_shown_file_takes_further_overrides_as_the_preset_does(more, tmp_path):
    """The start follows the reference, [plant]'s vehicle keys the backend, [nominal]'s follow_plant: in the file
    as in the preset."""
    from blfquad.scenarios.loader import build_config

    path = tmp_path / "shown.toml"
    path.write_text(show("paper"))
    assert_same_resolved_config(build_config("paper", more), build_config(str(path), more))


def test_show_every_preset_round_trips():
    from blfquad.scenarios.loader import build_config, preset_names

    for preset in preset_names():
        import tempfile

        with tempfile.TemporaryDirectory() as d:
            path = Path(d) / f"{preset}.toml"
            path.write_text(show(preset))
            assert_same_resolved_config(build_config(preset), build_config(str(path)))


def test_show_applies_set_overrides_flat_controller_keys_included(tmp_path):
    import tomllib

    from blfquad.scenarios.loader import build_config

    sets = ["plant.mass=1.4", "controller.k1=[4,3,3,2,2,1.5]", 'disturbance.kind="none"']
    text = show("paper", *(a for s in sets for a in ("--set", s)))
    doc = tomllib.loads(text)
    assert doc["plant"]["mass"] == 1.4 and doc["disturbance"]["kind"] == "none"
    assert doc["controller"]["k1"] == [4, 3, 3, 2, 2, 1.5]  # still a plain key: it applies to the controller flown
    path = tmp_path / "s.toml"
    path.write_text(text)
    a, b = build_config("paper", sets), build_config(str(path))
    assert a.model_dump(exclude={"controller"}) == b.model_dump(exclude={"controller"})
    from blfquad.scenarios.loader import controller_gains

    assert controller_gains(a.controller, "ftaqc") == controller_gains(b.controller, "ftaqc")


def test_show_of_a_file_resolves_its_inherit(tmp_path):
    import tomllib

    (tmp_path / "mine.toml").write_text('inherit = "mocap"\n[plant]\nmotor_tau_s = 0.03\n')
    doc = tomllib.loads(show(str(tmp_path / "mine.toml")))
    assert doc["scenario"] == "mine" and doc["sensor"]["kind"] == "mocap" and doc["plant"]["motor_tau_s"] == 0.03
    assert "inherit" not in doc


def test_blfquad_run_of_the_shown_file_flies_as_the_preset(tmp_path):
    (tmp_path / "paper-shown.toml").write_text(show("paper"))
    common = ["-c", "pid", "--set", "duration_s=1", "--format", "csv"]
    a = blfquad("run", "paper", "--out", "a", *common, cwd=tmp_path)
    b = blfquad("run", "paper-shown.toml", "--out", "b", *common, cwd=tmp_path)
    assert a.returncode == 0 and b.returncode == 0, (a.stderr, b.stderr)
    da, db = (json.loads((tmp_path / d / "result.json").read_text()) for d in "ab")
    for d in (da, db):
        d.pop("wall_time_s")
    assert da == db  # same config (scenario name included), same metrics, same trajectory hash


@pytest.mark.parametrize(
    ("args", "culprit"),
    [(["papr"], "papr"), (["paper", "--set", "plant.mas=1"], "plant.mas"),
     (["paper", "--set", "controller.pid.kp=[-1,1,1,1,1,1]"], "controller.pid.kp")],
)  # fmt: skip
def test_show_bad_input_exits_2_with_one_line(args, culprit):
    from typer.testing import CliRunner

    from blfquad.cli import app

    res = CliRunner().invoke(app, ["show", *args])
    assert res.exit_code == 2, (res.stdout, res.exception)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("blfquad: error: ") and culprit in lines[0], res.stderr
    assert not res.stdout
