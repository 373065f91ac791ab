"""Trust: deterministic outputs, atomic writes, no code from data, and no traceback for any input."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

import blfquad
from blfquad.cli import app
from blfquad.scenarios.loader import ConfigError, build_config

RUN = [sys.executable, "-m", "blfquad", "run"]


def _run(args, cwd, **kw):
    return subprocess.run(RUN + args, cwd=cwd, capture_output=True, text=True, timeout=300, **kw)


def test_same_config_and_seed_give_byte_identical_files(tmp_path):
    outs = []
    for k in range(2):
        out = tmp_path / f"r{k}"
        p = _run(["paper", "-c", "ftaqc", "--out", str(out), "--set", "duration_s=3", "--seed", "7",
                  "--set", 'sensor.kind="mocap"'], tmp_path)
        assert p.returncode == 0, p.stderr
        outs.append(out)
    a, b = (json.loads((o / "result.json").read_text()) for o in outs)
    a.pop("wall_time_s"), b.pop("wall_time_s")
    assert a == b
    assert (outs[0] / "trajectory.parquet").read_bytes() == (outs[1] / "trajectory.parquet").read_bytes()


def sha256(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def trajectory_rows(path):
    import pyarrow.parquet as pq

    return pq.read_metadata(path).num_rows


def test_a_run_killed_at_any_instant_leaves_old_or_complete_files(tmp_path):
    out = tmp_path / "out"
    first = _run(["paper", "-c", "pid", "--out", str(out), "--set", "duration_s=2"], tmp_path)
    assert first.returncode == 0
    old = (out / "result.json").read_bytes()
    traj = out / "trajectory.parquet"
    old_rows = trajectory_rows(traj)
    for delay in (0.5, 1.5, 2.5, 3.5, 4.5):
        proc = subprocess.Popen(RUN + ["paper", "-c", "pid", "--out", str(out), "--set", "duration_s=8"],
                                cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(delay)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        data = (out / "result.json").read_bytes()
        assert data == old or json.loads(data)["samples"] == 8000
        rows = trajectory_rows(traj)
        assert rows in (old_rows, 8000)
        if data != old:  # a new result.json: its trajectory is in place, the very one it was written with
            assert json.loads(data)["trajectory"]["sha256"] == sha256(traj) and rows == 8000
            old, old_rows = data, rows
        assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == [
            "result.json", "trajectory.parquet"]  # fmt: skip
    assert not [p for p in os.listdir(out) if p.endswith(".tmp")]  # no half file beside the pair
    again = _run(["paper", "-c", "pid", "--out", str(out), "--set", "duration_s=1"], tmp_path)
    assert again.returncode == 0
    assert sorted(os.listdir(out)) == ["result.json", "trajectory.parquet"]  # killed writers' folders removed


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_during_the_trajectory_write_leaves_the_old_pair(tmp_path, signum):
    out = tmp_path / "out"
    first = _run(["paper", "-c", "pid", "--out", str(out), "--set", "duration_s=2"], tmp_path)
    assert first.returncode == 0, first.stderr
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    stamp = (out / "result.json").stat().st_mtime_ns
    proc = subprocess.Popen(RUN + ["paper", "-c", "pid", "--out", str(out), "--set", "duration_s=60", "--format",
                                   "csv"], cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)  # fmt: skip
    deadline = time.monotonic() + 240
    while proc.poll() is None and time.monotonic() < deadline:  # the write has begun: anything new in the folder
        if set(os.listdir(out)) != set(before) or (out / "result.json").stat().st_mtime_ns != stamp:
            break
        time.sleep(0.005)
    time.sleep(0.2)  # well inside the trajectory's encoding (a 60-s CSV takes seconds)
    assert proc.poll() is None, "the run ended before it could be stopped"
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode != 0 and "Traceback" not in err.decode()
    if signum == signal.SIGTERM:
        assert proc.returncode == -signal.SIGTERM  # still ended by the signal, after removing its temporary folder
    after = {p.name: p.read_bytes() for p in out.iterdir()}
    assert after == before  # the old result.json beside the old trajectory, nothing else: no temporary folder


def test_an_unlogged_write_removes_the_trajectory_of_an_earlier_run(tmp_path):
    from blfquad.simulation.result import Result

    logged = blfquad.simulate("paper", "pid", sets=["duration_s=0.1"])
    logged.write(tmp_path, mat=True)
    assert sorted(os.listdir(tmp_path)) == ["result.json", "trajectory.mat", "trajectory.parquet"]
    logged.write(tmp_path, format="csv")  # another format: the parquet and the .mat of the earlier write go
    assert sorted(os.listdir(tmp_path)) == ["result.json", "trajectory.csv"]
    unlogged = blfquad.simulate("paper", "pid", sets=["duration_s=0.2"], log=False)
    assert unlogged.write(tmp_path) == [tmp_path / "result.json"]
    assert os.listdir(tmp_path) == ["result.json"]
    doc = json.loads((tmp_path / "result.json").read_text())
    assert doc["trajectory"] is None and doc["samples"] == 200
    assert Result.load(tmp_path).log.shape[0] == 0


def test_toml_is_data_not_code(tmp_path):
    marker = tmp_path / "pwned"
    evil = tmp_path / "evil.toml"
    evil.write_text(f'inherit = "paper"\nscenario = "__import__(\'os\').system(\'touch {marker}\')"\n')
    cfg = build_config(str(evil), ["duration_s=0.01"])
    assert cfg.scenario.startswith("__import__")  # kept as an inert string
    with pytest.raises(ConfigError):
        build_config(str(evil), [f"reference.kind=__import__('os').system('touch {marker}')"])
    assert not marker.exists()


def test_initial_error_outside_the_initial_barrier_is_refused_for_ftaqc():
    from blfquad.simulation.runner import resolve

    with pytest.raises(ConfigError, match=r"^initial.position: .*Phi_\{2,1\}\(0\)"):
        resolve("paper", "ftaqc", ["initial.position=[0,0,2]"])
    with pytest.raises(ConfigError, match=r"^initial.velocity: "):
        resolve("paper", "ftaqc", ["initial.velocity=[3,0,0]"])
    resolve("paper", "pid", ["initial.position=[0,0,2]"])  # a baseline has no barrier to start inside


KEYS = ["duration_s", "plant.mass", "plant.jxx", "quantizer.rho", "quantizer.u_min", "boundary.l", "boundary.mu0",
        "boundary.a", "controller.k1", "controller.filter_wn", "reference.kind", "reference.period_s",
        "initial.position", "sensor.kind", "disturbance.scale", "plant.rotor_fault_index", "plant.bogus",
        "nope", "limits.tilt_max_rad", "control_dt_s", "boundary2.mue", "controller.ftaqc.k2", "quantizer"]
VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-10, 10).map(str),
    st.sampled_from(['"circle"', '"mocap"', "true", "[1,2,3]", "[1,1,1,1,1,1]", "[0,1.5,2.0]", "nan", "inf",
                     "-inf", '"paper-helix"', "{a=1}", "[", "'x'", "", "1e400", "0", "-1"]),
    st.text(max_size=8),
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.sampled_from(KEYS), VALUES), max_size=3), st.sampled_from(["ftaqc", "pid", "fls-pid"]))
def test_any_set_overrides_give_a_run_or_exit_2_never_a_traceback(tmp_path_factory, sets, controller):
    out = tmp_path_factory.mktemp("h")
    args = ["run", "paper", "-c", controller, "--out", str(out), "--set", "duration_s=0.02"]
    for key, value in sets:
        args += ["--set", f"{key}={value}"]
    res = CliRunner().invoke(app, args)
    assert res.exit_code in (0, 2), (args, res.output, res.exception)
    assert "Traceback" not in res.output
    if res.exit_code == 2:
        lines = [ln for ln in res.output.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("blfquad: error: "), res.output
    else:
        assert (out / "result.json").exists()


@settings(max_examples=40, deadline=None)
@given(st.text(max_size=200))
def test_any_toml_document_gives_a_run_or_exit_2(tmp_path_factory, text):
    d = tmp_path_factory.mktemp("t")
    path = d / "s.toml"
    path.write_text('inherit = "paper"\nduration_s = 0.02\n' + text)
    res = CliRunner().invoke(app, ["run", str(path), "-c", "pid", "--out", str(d / "o")])
    assert res.exit_code in (0, 2), (text, res.output, res.exception)
    assert "Traceback" not in res.output


def test_a_logged_flight_too_long_for_memory_is_refused_naming_duration():
    from blfquad.simulation.runner import simulate

    with pytest.raises(ConfigError, match=r"^duration_s: a logged flight of 40,000,000 samples"):
        simulate("paper", "pid", sets=["duration_s=40000"])
    res = CliRunner().invoke(app, ["run", "paper", "-c", "pid", "--set", "duration_s=40000"])
    assert res.exit_code == 2 and "duration_s" in res.output and "Traceback" not in res.output
