"""What the command line refuses, and that a refused run writes nothing (issue 24): the key named in a --set value
that is not TOML, a key set explicitly without effect (its default included), another controller's table, a
Python controller whose return is refused (run and batch), and the statuses result.json can carry."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CTRL = "bad" + ".py"  # written into each test's folder (a name, not a file of the repository)
BAD_CONTROLLER = """
class Bad:
    def reset(self):
        pass

    def update(self, t, state, reference):
        return [9.81, 0.0, 0.0]
"""


def invoke(tmp_path: Path, monkeypatch, *args: str):
    from typer.testing import CliRunner

    from blfquad.cli import app

    monkeypatch.chdir(tmp_path)
    return CliRunner().invoke(app, list(args))


def one_error_line(res) -> str:
    assert res.exit_code == 2, (res.stdout, res.stderr, res.exception)
    assert isinstance(res.exception, SystemExit)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("blfquad: error: "), res.stderr
    assert "Traceback" not in res.stdout + res.stderr
    return lines[0][len("blfquad: error: ") :]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["run", "paper", "--set", "duration_s=[1,2"], "--set duration_s=[1,2: not a TOML value"),
        (
            ["run", "paper", "--set", 'sensor.kind="ideal"', "--set", "sensor.position_latency_s=0.01"],
            "sensor.position_latency_s: has no effect with sensor.kind = 'ideal'",
        ),
        (
            ["batch", "paper", "-n", "2", "--set", 'sensor.kind="ideal"', "--set", "sensor.position_latency_s=0.01"],
            "sensor.position_latency_s: has no effect with sensor.kind = 'ideal'",
        ),
        (
            ["run", "paper", "-c", "pid", "--set", "controller.ftaqc.k1=[3,3,3,2,2,1.5]"],
            "--set controller.ftaqc.k1: has no effect: pid flies, not ftaqc",
        ),
        (
            ["batch", "paper", "-c", "pid", "--runs", "2", "--set", "controller.ftaqc.k1=[3,3,3,2,2,1.5]"],
            "--set controller.ftaqc.k1: has no effect: pid flies, not ftaqc",
        ),
        (
            ["batch", "paper", "-c", "pid", "--runs", "2", "--vary", "controller.ftaqc.k1[0]=uniform:1:2"],
            "--vary controller.ftaqc.k1[0]: has no effect: pid flies, not ftaqc",
        ),
        (
            ["theorem", "paper", "--set", "controller.pid.kp=[1,1,1,1,1,1]"],
            "--set controller.pid.kp: has no effect: ftaqc flies, not pid",
        ),
        (
            ["run", "paper", "-c", f"{CTRL}:Bad", "--set", "controller.ftaqc.k1=[3,3,3,2,2,1.5]"],
            "--set controller.ftaqc.k1: has no effect: the controller that flies is your own",
        ),
    ],
    ids=["not-toml", "explicit-default-run", "explicit-default-batch", "other-table-run", "other-table-batch",
         "other-table-vary", "other-table-theorem", "python-controller-gains"],
)  # fmt: skip
def test_a_refusal_is_one_line_naming_the_key_and_writes_nothing(tmp_path, monkeypatch, args, message):
    (tmp_path / CTRL).write_text(BAD_CONTROLLER)
    res = invoke(tmp_path, monkeypatch, *args, "--out", "out", "--set", "duration_s=0.01")
    line = one_error_line(res)
    assert line.startswith(message) or line.startswith(f"scenario paper: {message}"), line
    assert not (tmp_path / "out").exists()


def test_the_flown_controllers_own_table_and_the_files_other_tables_are_accepted(tmp_path, monkeypatch):
    # the paper preset carries every controller's table; an explicit key of the flown one's acts
    res = invoke(
        tmp_path, monkeypatch, "run", "paper", "-c", "pid", "--set", "controller.pid.kp=[6,6,6,6,6,6]",
        "--set", "duration_s=0.05", "--out", "out",
    )  # fmt: skip
    assert res.exit_code == 0, (res.stdout, res.stderr, res.exception)
    assert (tmp_path / "out" / "result.json").is_file()


@pytest.mark.parametrize("command", [["run"], ["batch", "--runs", "2"]])
def test_a_refused_python_controller_leaves_no_out_folder(tmp_path, monkeypatch, command):
    (tmp_path / CTRL).write_text(BAD_CONTROLLER)
    res = invoke(
        tmp_path, monkeypatch, command[0], "paper", *command[1:], "-c", f"{CTRL}:Bad", "--set", "duration_s=0.05",
        "--out", "deep/out",
    )  # fmt: skip
    assert "controller.update: must return 4 values (U_1..U_4)" in one_error_line(res)
    assert not (tmp_path / "deep" / "out").exists()


def test_a_refused_python_controller_keeps_an_existing_out_folder_as_it_was(tmp_path, monkeypatch):
    (tmp_path / CTRL).write_text(BAD_CONTROLLER)
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "mine.txt").write_text("kept")
    res = invoke(tmp_path, monkeypatch, "run", "paper", "-c", f"{CTRL}:Bad", "--set", "duration_s=0.05", "--out", "out")
    one_error_line(res)
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["mine.txt"]


def test_result_schema_lists_every_status_a_run_can_end_with():
    from blfquad.simulation.summary import STATUS_NAMES

    text = (ROOT / "docs" / "result-schema.md").read_text()
    row = next(line for line in text.splitlines() if line.startswith("| `status` |"))
    listed = set(re.findall(r"`([a-z_]+)`", row)) - {"status"}
    assert listed == set(STATUS_NAMES.values())


def test_a_value_with_a_line_breaking_character_is_shown_on_one_line():
    """Hypothesis found ``--set duration_s=0\\x1e0`` (tests/test_trust.py): the message printed the record
    separator as it was, and every reader that splits lines as Python does saw two lines. Every character that
    is not printable is written as its escape."""
    from typer.testing import CliRunner

    from blfquad.cli import app
    from blfquad.errors import one_line

    for ch in ("\x1e", "\n", "\u2028", "\x85", "\r", "\x00"):
        res = CliRunner().invoke(app, ["run", "paper", "--set", f"duration_s=0{ch}0"])
        lines = res.output.strip().splitlines()
        assert res.exit_code == 2 and len(lines) == 1, (repr(ch), res.output)
        assert repr(ch)[1:-1] in lines[0]
    assert one_line("a\tb\u00e9") == "a\\tb\u00e9"  # printable text, accents included, is kept
