"""The logged flight streamed to Parquet in spans (simulation/streaming.py, ``blfquad run``'s way): the same
flight as the in-memory one, bit for bit, in bounded memory."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

import blfquad
from blfquad.cli import app
from blfquad.simulation.result import Result, log_columns
from blfquad.simulation.runner import resolve
from blfquad.simulation.streaming import fly_streamed, streamable

DEAD_ROTOR = ["plant.rotor_fault_index=1", "plant.rotor_fault_time_s=1.0", "plant.rotor_fault_effectiveness=0.0"]


def _streamed(tmp_path, controller, sets, log_every=1, chunk=700):
    cfg, gains = resolve("paper", controller, sets, None)
    res, stream = fly_streamed(cfg, controller, gains, tmp_path, log_every=log_every, chunk=chunk)
    try:
        res.write(tmp_path, streamed=stream)
    finally:
        stream.discard()
    return res, Result.load(tmp_path)


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and np.array_equal(a.view(np.int64), np.ascontiguousarray(b).view(np.int64))


@pytest.mark.parametrize(
    ("controller", "sets", "log_every"),
    [
        ("ftaqc", ["duration_s=2.5"], 1),  # spans of 700: the last one short
        ("ftaqc-lag", ["duration_s=2.5", 'sensor.kind="mocap"'], 3),  # the sensor's noise across spans
        ("se3", ["duration_s=2.5", 'sensor.kind="mocap"', 'sensor.estimator="kalman"'], 1),  # the filter's state
        ("pid", ["duration_s=3", *DEAD_ROTOR], 1),  # a flight that diverges in its second span
    ],
)
def test_a_streamed_flight_is_the_in_memory_flight_bit_for_bit(tmp_path, controller, sets, log_every):
    ref = blfquad.simulate("paper", controller, sets=sets)
    res, back = _streamed(tmp_path, controller, sets, log_every=log_every)
    assert [v.hex() for v in res.summary] == [v.hex() for v in ref.summary]
    assert res.status == ref.status and res.samples == ref.samples
    assert _same_bits(back.log, ref.log[: ref.samples : log_every])
    doc = json.loads((tmp_path / "result.json").read_text())
    data = (tmp_path / "trajectory.parquet").read_bytes()
    assert doc["trajectory"] == {"file": "trajectory.parquet", "format": "parquet", "rows": back.log.shape[0],
                                 "log_every": log_every, "sha256": hashlib.sha256(data).hexdigest()}  # fmt: skip
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.json", "trajectory.parquet"]  # no temp folder


def test_a_streamed_file_has_the_in_memory_files_schema_and_options(tmp_path):
    ref = blfquad.simulate("paper", "pid", sets=["duration_s=1.5"])
    ref.write(tmp_path / "memory")
    _streamed(tmp_path / "stream", "pid", ["duration_s=1.5"], chunk=400)
    a, b = (pq.ParquetFile(tmp_path / w / "trajectory.parquet") for w in ("memory", "stream"))
    assert a.schema_arrow == b.schema_arrow and a.schema_arrow.metadata == b.schema_arrow.metadata
    assert [f.name for f in b.schema_arrow] == [n for n, _ in log_columns()]
    assert b.metadata.num_row_groups == 4 and a.metadata.num_row_groups == 1  # a row group a span
    col = b.metadata.row_group(0).column(1)
    assert col.compression == "ZSTD" and "BYTE_STREAM_SPLIT" in col.encodings


def test_blfquad_run_streams_parquet_and_keeps_the_in_memory_way_for_the_others(tmp_path):
    cfg, _ = resolve("paper", "pid", ["duration_s=1"], None)
    assert streamable(cfg, "pid", "parquet", mat=False)
    assert not streamable(cfg, "pid", "parquet", mat=True) and not streamable(cfg, "pid", "csv", mat=False)
    assert not streamable(cfg, object(), "parquet", mat=False)  # a Python controller
    runner = CliRunner()
    out = tmp_path / "run"
    got = runner.invoke(app, ["run", "paper", "-c", "pid", "--set", "duration_s=1.2", "--log-every", "5", "--out",
                              str(out)])  # fmt: skip
    assert got.exit_code == 0, got.output
    ref = blfquad.simulate("paper", "pid", sets=["duration_s=1.2"])
    back = Result.load(out)
    assert _same_bits(back.log, ref.log[::5]) and back.log_every == 5
    assert back.metrics == ref.metrics and back.status == ref.status and back.samples == ref.samples
    assert sorted(p.name for p in out.iterdir()) == ["result.json", "trajectory.parquet"]


def test_a_chunk_below_one_is_refused(tmp_path):
    cfg, gains = resolve("paper", "pid", ["duration_s=0.1"], None)
    with pytest.raises(ValueError, match="chunk"):
        fly_streamed(cfg, "pid", gains, tmp_path, chunk=0)


def test_the_flights_and_the_spans_share_one_engine(tmp_path):
    """One compiled engine per controller, one signature: simulate flies a flight as one span of the engine that
    streaming flies in several (so a cold blfquad run compiles what every other flight uses)."""
    from blfquad.simulation import engine as en

    blfquad.simulate("paper", "pid", sets=["duration_s=0.05"], log=False)
    _streamed(tmp_path, "pid", ["duration_s=0.05"], chunk=20)
    assert [str(s[-1]) for s in en.closed_loop(en.CONTROLLER_IDS["pid"]).signatures] == ["UniTuple(int64 x 2)"]


def test_a_gain_refused_when_packed_exits_2_and_writes_nothing(tmp_path):
    """The packing's own checks (ftaqc-lag's kh_max < 1) come after the output folder is made: the streamed run
    refuses as the in-memory one does, one line, exit 2, no folder left."""
    out = tmp_path / "o"
    for fmt in ("parquet", "csv"):  # streamed, in memory
        got = CliRunner().invoke(app, ["run", "paper", "-c", "ftaqc-lag", "--set", "controller.ftaqc-lag.kh_max=1.5",
                                       "--format", fmt, "--out", str(out)])  # fmt: skip
        lines = got.output.strip().splitlines()
        assert got.exit_code == 2 and len(lines) == 1, got.output
        assert lines[0].startswith("blfquad: error: controller.ftaqc-lag.kh_max: must be in [0, 1)"), lines
        assert not out.exists()
