"""`blfquad reproduce` end to end, shortened (the test-only --set override)."""

from __future__ import annotations

import json

import matplotlib.image as mpimg
import pytest
from typer.testing import CliRunner

from blfquad.analysis.reproduce import COMPARISONS, CONTROLLERS, PAPER_TABLE3, TABLE_AXES
from blfquad.cli import app

FIGS = ["fig02.png"] + [f"fig{n:02d}.png" for n in range(5, 13)]


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep")
    res = CliRunner().invoke(app, ["reproduce", "--out", str(out), "--set", "duration_s=4"])
    assert res.exit_code == 0, res.output
    return out, res.output


def test_every_file_is_written(reproduced):
    out, _ = reproduced
    for name in ["table3.json", "table3.md", "theorem1.json", "theorem1.png", *FIGS]:
        assert (out / name).stat().st_size > 0, name
    for c in CONTROLLERS:
        assert (out / c / "result.json").exists() and (out / c / "trajectory.parquet").exists()


def test_table3_measured_values_equal_each_runs_result_json(reproduced):
    out, _ = reproduced
    doc = json.loads((out / "table3.json").read_text())
    assert doc["paper"] == PAPER_TABLE3
    for c in ("ftaqc", "fls-pid"):
        run = json.loads((out / c / "result.json").read_text())
        assert run["duration_s"] == 4.0
        for a in TABLE_AXES:
            assert doc["measured"][c][a] == run["metrics"][a]
        assert doc["actuation"][c] == run["actuation"] and run["actuation"]["samples"] == 2000  # from 2 s of 4
    assert set(doc["measured_equal_budget"]) == set(CONTROLLERS)
    assert set(doc["comparisons"]) == set(COMPARISONS)
    for comp in doc["comparisons"].values():
        meas = comp["measured"]
        for c, w in comp["wins_vs_fls_pid"].items():
            assert w == sum(meas[c][a][m] < meas["fls-pid"][a][m] for a in TABLE_AXES for m in ("mvte", "rmsvte"))


def test_figures_are_valid_pngs(reproduced):
    out, _ = reproduced
    for name in FIGS:
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n", name
        img = mpimg.imread(out / name)
        assert img.shape[0] > 300 and img.shape[1] > 500, name


def test_markdown_table_has_paper_and_measured_columns_for_each_metric(reproduced):
    out, output = reproduced
    md = (out / "table3.md").read_text()
    for a in TABLE_AXES:
        assert f"| {a} | MVTE | {PAPER_TABLE3['ftaqc'][a]['mvte']:.4f} |" in md
    assert "of 8 measured numbers" in md
    assert "Table 3" in output and "wrote" in output
    assert md.count("| rotor total-variation rate [N/s] |") == len(COMPARISONS)  # beside each comparison
    assert "What the rotors were asked to do" in output
    assert "# Theorem 1 in numbers" in md and "| c (eq. 56) | 4 | 4 | 5 | 4 | 4 | 3 |" in md  # Table 2's gains
    assert "Theorem 1 (paper / ftaqc" in output


def test_table3_json_keeps_theorem1_jsons_numbers(reproduced):
    out, _ = reproduced
    doc = json.loads((out / "table3.json").read_text())
    thm = json.loads((out / "theorem1.json").read_text())
    assert doc["theorem1"]["c"] == thm["c"] and doc["theorem1"]["Y"] == thm["Y"]
    assert doc["theorem1"]["T_r"] == thm["T_r"]["at_beta_Gamma"]
    assert thm["duration_s"] == 4.0 and thm["scenario"] == "paper"


def test_the_engine_warmer_says_each_engine_it_has_and_a_failing_one_does_not_hang():
    """reproduce's second process (issue 14: on an empty cache the two cores compile at once)."""
    from blfquad.analysis.reproduce import EngineWarmer

    w = EngineWarmer(("pid",))
    w.wait_for("pid")
    w.close()
    assert w.proc is None or w.ready == {"pid"}
    bad = EngineWarmer(("no-such-controller", "pid"))
    bad.wait_for("pid")  # the helper raised on the first name: it ends, and waiting ends with it
    bad.close()
    assert "pid" not in bad.ready and (bad.proc is None or bad.proc.returncode != 0)


def test_the_console_tables_fit_80_columns_with_every_name_whole():
    """Issue 24: at 80 columns (a terminal, a log file) no cell wraps and ftaqc-lag is not cut to ftaqc-..."""
    import io

    from rich.console import Console

    from blfquad.analysis.reproduce import ACTUATION_ROWS, console_tables

    big = {a: {"mvte": 12.3456, "rmsvte": 0.0123} for a in TABLE_AXES}
    act = {k: 1234567 if fmt.startswith(",") else 0.987 for k, _, fmt in ACTUATION_ROWS}  # 60 s: < 60,000 samples
    doc = {"measured": {c: big for c in CONTROLLERS}, "actuation": {c: act for c in CONTROLLERS}}
    buf = io.StringIO()
    console = Console(file=buf, width=80, force_terminal=False, color_system=None)
    for tab in console_tables(doc):
        console.print(tab)
    lines = buf.getvalue().splitlines()
    assert max(len(line) for line in lines) <= 80
    assert not any("..." in line or "\u2026" in line for line in lines)  # nothing cut
    for c in CONTROLLERS:  # one line per source in each Table 3 table, all four states on it
        rows = [line for line in lines if line.split()[:2] == ["sim", c]]
        assert len(rows) == 2 and all(line.count("12.3456") == 4 or line.count("0.0123") == 4 for line in rows), rows
    header = next(line for line in lines if "ftaqc-lag" in line and "fls-pid" in line)  # the actuation table's
    assert all(c in header.split() for c in CONTROLLERS)
    assert sum(line.count("1,234,567") == 5 for line in lines) == 3  # each count row whole, on one line
    assert "U1 std [m/s^2]" in buf.getvalue() and "MVTE [m, rad]" in buf.getvalue()  # brackets are text
