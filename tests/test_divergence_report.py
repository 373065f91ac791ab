"""A diverged flight reports its margins up to the blow-up, and when and where it diverged (issue 24): the
errors of a diverging flight run far past their barriers (margins of -1e75) before the plant's checks end it, so
``constraints`` keeps the margins before the first error beyond twice its barrier, and ``divergence`` the rest."""

from __future__ import annotations

import pytest

import blfquad
from blfquad.simulation import engine as en
from blfquad.simulation import summary as sm
from blfquad.simulation.batch.rows import TAIL_COLUMNS, run_rows
from blfquad.simulation.result import Result

SETS = ["plant.command_delay_s=0.09", "duration_s=1"]  # ftaqc with a 90 ms command delay: tilts over at 0.27 s


@pytest.fixture(scope="module")
def diverged() -> Result:
    res = blfquad.simulate("paper", "ftaqc", sets=SETS, log=False)
    assert res.status == "diverged"
    return res


def test_a_diverged_flight_reports_its_margins_up_to_the_blow_up(diverged):
    doc = diverged.to_dict()
    div, c = doc["divergence"], doc["constraints"]
    assert div["time_s"] == doc["status_time_s"] and div["cause"] == doc["status_detail"] == "tilt beyond 90 degrees"
    assert div["channel"] in ("phi", "theta")
    assert 0.0 < div["blow_up_time_s"] < div["time_s"] and div["blow_up_channel"] in sm.AXES
    # the margins before the blow-up are at least the floor; the whole flight's went further
    assert en.MARGIN_FLOOR <= c["min_margin"] < 1.0 and en.MARGIN_FLOOR <= c["min_margin_raw"] < 1.0
    assert div["min_margin_flown"] < en.MARGIN_FLOOR and div["min_margin_flown"] < c["min_margin"]
    assert float(diverged.summary[en.R_MIN_MARGIN]) == div["min_margin_flown"]


def test_a_diverged_result_json_loads_back_the_same(diverged, tmp_path):
    diverged.write(tmp_path, format="npz")
    back = Result.load(tmp_path)
    assert back.to_dict()["divergence"] == diverged.to_dict()["divergence"]
    assert back.constraints == diverged.constraints


def test_runs_csv_carries_the_bounded_margin_and_the_divergence_channel(diverged):
    (row,) = run_rows([0], [0], [[]], [None], diverged.summary[None, :], [0.001], [diverged.transmissions])
    cells = dict(zip(["run", "seed", *TAIL_COLUMNS], row, strict=True))
    assert cells["divergence_channel"] == diverged.to_dict()["divergence"]["channel"]
    assert float(cells["min_margin"]) == diverged.constraints["min_margin"] >= en.MARGIN_FLOOR


def test_a_flight_that_does_not_diverge_has_no_divergence_and_its_full_margin():
    res = blfquad.simulate("paper", "ftaqc", sets=["duration_s=1"], log=False)
    assert res.status == "ok" and res.to_dict()["divergence"] is None
    assert res.constraints["min_margin"] == float(res.summary[en.R_MIN_MARGIN])
