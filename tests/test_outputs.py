"""The files of one flight: result.json with its trajectory (Parquet, CSV, npz), written as one unit and loaded
back by ``Result.load``, including the trajectory.csv folders of earlier versions."""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
from pathlib import Path

import numpy as np
import pytest

import blfquad
from blfquad.simulation import engine as en
from blfquad.simulation.result import FORMATS, Result, _SignalGuard, log_columns

OLD = Path(__file__).parent / "data" / "result-v0.1.0-csv"  # written by blfquad 0.1.0 before this change (97278c9)
NAMES = [n for n, _ in log_columns()]


@pytest.fixture(scope="module")
def flights() -> dict[str, Result]:
    """A plain flight, one that diverges at once, one that breaches its barrier, one that hits the rotor limits."""
    return {
        "ok": blfquad.simulate("paper", "pid", sets=["duration_s=0.3"], seed=5),
        "diverged": blfquad.simulate("paper", "pid", sets=["duration_s=0.3", "limits.box_m=1.0"]),
        "violated": blfquad.simulate("paper-verbatim", "ftaqc", sets=["duration_s=1.2"]),
        "rotor-limit": blfquad.simulate("rotor-saturation", "ftaqc", sets=["duration_s=0.2"]),
    }


def json_doc(folder: Path) -> dict:
    return json.loads((folder / "result.json").read_text())


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("kind", ["ok", "diverged", "violated", "rotor-limit"])
def test_load_gives_back_what_write_wrote_in_every_format(flights, tmp_path, fmt, kind):
    res = flights[kind]
    assert res.status == {"ok": "ok", "diverged": "diverged", "violated": "constraint_violated"}.get(kind, "ok")
    assert ("rotor_limit" in res.events) == (kind == "rotor-limit")
    paths = res.write(tmp_path, format=fmt)
    assert paths == [tmp_path / "result.json", tmp_path / f"trajectory.{fmt}"]
    back = Result.load(tmp_path)
    np.testing.assert_array_equal(back.log, res.log[: res.samples])
    doc = json_doc(tmp_path)
    assert back.to_dict(doc["trajectory"]) == doc  # status, metrics, constraints, events: to the last bit
    assert (back.status, back.metrics, back.events) == (res.status, res.metrics, res.events)
    np.testing.assert_array_equal(back.column("z"), res.column("z"))


def test_log_every_keeps_every_nth_row_from_the_first_and_leaves_the_metrics(flights, tmp_path):
    res = flights["ok"]
    res.write(tmp_path / "all")
    res.write(tmp_path / "every", log_every=4)
    every, full = json_doc(tmp_path / "every"), json_doc(tmp_path / "all")
    assert every["trajectory"]["rows"] == 75 and every["trajectory"]["log_every"] == 4
    assert {k: v for k, v in every.items() if k not in ("trajectory", "wall_time_s")} == {
        k: v for k, v in full.items() if k not in ("trajectory", "wall_time_s")
    }
    back = Result.load(tmp_path / "every")
    assert back.log_every == 4 and back.samples == 300
    np.testing.assert_array_equal(back.log, res.log[:300:4])
    back.write(tmp_path / "again", log_every=2)  # a decimated log decimated again: every 8th control sample
    assert json_doc(tmp_path / "again")["trajectory"]["log_every"] == 8
    np.testing.assert_array_equal(Result.load(tmp_path / "again").column("t"), res.column("t")[::8])


@pytest.mark.parametrize("bad", [{"format": "hdf5"}, {"log_every": 0}, {"log_every": 1.5}, {"log_every": True}])
def test_write_refuses_an_unknown_format_or_a_bad_stride_before_touching_the_folder(flights, tmp_path, bad):
    with pytest.raises(ValueError, match=next(iter(bad))):
        flights["ok"].write(tmp_path / "o", **bad)
    assert not (tmp_path / "o").exists()


def test_same_result_gives_the_same_bytes_in_every_format(flights, tmp_path):
    for fmt in FORMATS:
        flights["ok"].write(tmp_path / "a", format=fmt)
        flights["ok"].write(tmp_path / "b", format=fmt)
        name = f"trajectory.{fmt}"
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), fmt


def test_load_refuses_a_trajectory_that_another_write_left(flights, tmp_path):
    flights["ok"].write(tmp_path / "a")
    flights["diverged"].write(tmp_path / "b")
    shutil.copy(tmp_path / "b" / "trajectory.parquet", tmp_path / "a" / "trajectory.parquet")
    with pytest.raises(ValueError, match="sha256"):
        Result.load(tmp_path / "a")


def test_load_reads_a_folder_written_by_an_earlier_version_with_its_trajectory_csv(tmp_path):
    doc = json_doc(OLD)
    assert "trajectory" not in doc  # the layout before result.json named its trajectory
    res = Result.load(OLD)
    assert res.status == doc["status"] and res.metrics == doc["metrics"] and res.samples == 20 == doc["samples"]
    again = res.to_dict()
    assert {k: v for k, v in again.items() if k in doc} == doc  # every key it had, as it had it
    assert again["metrics_window"]["from_s"] == 0.0 and again["metrics_window"]["samples"] == 20  # every sample
    assert again["quantizer"] == {"transmissions": doc["quantizer"]["transmissions"]}  # no link figures invented
    with (OLD / "trajectory.csv").open(newline="") as fh:
        rows = list(csv.reader(fh))
    old = len(rows[0])  # the columns of its layout: every column up to the estimate (issue 22), which it lacks
    assert [c.split(" [")[0] for c in rows[0]] == NAMES[:old] and NAMES[old:] == [f"{n}_est" for n in NAMES[1:13]]
    np.testing.assert_array_equal(res.log[:, :old], np.array(rows[1:], dtype=float))
    assert np.isnan(res.log[:, old:]).all()
    assert res.log.shape == (20, en.L_SIZE) and res.log_every == 1
    shutil.copytree(OLD, tmp_path / "run")
    res.write(tmp_path / "run")  # written again by this version: the old CSV goes, result.json names the parquet
    assert sorted(os.listdir(tmp_path / "run")) == ["result.json", "trajectory.parquet"]
    assert json_doc(tmp_path / "run")["trajectory"]["file"] == "trajectory.parquet"
    np.testing.assert_array_equal(Result.load(tmp_path / "run").log, res.log)


def test_load_fills_the_columns_an_older_layout_lacked_with_nan(tmp_path):
    """Before the ftaqc-lag commit the log had no xi_* columns and result.json no raw-error constraints."""
    with (OLD / "trajectory.csv").open(newline="") as fh:
        rows = list(csv.reader(fh))
    keep = [j for j, c in enumerate(rows[0]) if not c.startswith("xi_")]
    folder = tmp_path / "older"
    folder.mkdir()
    with (folder / "trajectory.csv").open("w", newline="") as fh:
        csv.writer(fh, lineterminator="\n").writerows([[r[j] for j in keep] for r in rows])
    doc = json_doc(OLD)
    for key in ("violations_raw", "min_margin_raw"):
        del doc["constraints"][key]
    (folder / "result.json").write_text(json.dumps(doc, indent=2) + "\n")
    res = Result.load(folder)
    assert res.metrics == doc["metrics"] and res.constraints["violations"] == doc["constraints"]["violations"]
    full = Result.load(OLD).log
    xi = [NAMES.index(f"xi_{a}") for a in ("x", "y", "z", "phi", "theta", "psi")]
    assert np.isnan(res.log[:, xi]).all()
    others = [j for j in range(en.L_SIZE) if j not in xi]
    np.testing.assert_array_equal(res.log[:, others], full[:, others])


def test_parquet_carries_each_unit_in_its_field_and_the_file_metadata(flights, tmp_path):
    import pyarrow.parquet as pq

    flights["ok"].write(tmp_path)
    schema = pq.read_schema(tmp_path / "trajectory.parquet")
    assert {f.name: f.metadata[b"unit"].decode() for f in schema} == dict(log_columns())
    assert json.loads(schema.metadata[b"units"]) == dict(log_columns())  # for readers that skip Arrow's schema


def test_a_signal_while_the_files_are_moved_into_place_waits_until_the_move_is_done():
    reached = []
    with pytest.raises(KeyboardInterrupt), _SignalGuard() as guard:
        with guard.held():
            os.kill(os.getpid(), signal.SIGINT)
            reached.append("the moves went on")
        reached.append("not here")
    assert reached == ["the moves went on"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored


def test_a_run_and_its_write_import_neither_pandas_nor_matplotlib(tmp_path):
    """The warm start (issue 14): ``blfquad run`` loads what it flies and writes; pandas (0.25 s to import) and
    matplotlib are for the figures and ``Result.to_pandas`` only."""
    import subprocess
    import sys

    code = (
        "import sys; from blfquad.cli import main; sys.argv = ['blfquad', 'run', 'paper', '--controller', 'pid', "
        f"'--set', 'duration_s=0.01', '--out', {str(tmp_path)!r}]\n"
        "try:\n    main()\nexcept SystemExit as e:\n    assert not e.code, e.code\n"
        "print(sorted(m for m in ('pandas', 'matplotlib') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "[]", out.stdout + out.stderr
    assert (tmp_path / "result.json").exists() and (tmp_path / "trajectory.parquet").exists()
