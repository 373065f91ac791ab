"""The figures the docs quote agree with a fresh run (scripts/evidence.py, docs/evidence.json, docs/evidence.md).

Every case of scripts/evidence.py flies what a page quotes and renders the quoted phrases; each phrase must be on
its page and equal to the one stored in docs/evidence.json. The quick cases fly here (about 35 s), the long one
(the ablation, about 100 s) with the ``long`` marker: ``make test-long``, which .ci/run runs too.
"""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _module():
    spec = importlib.util.spec_from_file_location("evidence", ROOT / "scripts" / "evidence.py")
    mod = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    sys.modules["evidence"] = mod  # dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


ev = _module()
STORED = json.loads((ROOT / "docs" / "evidence.json").read_text(encoding="utf-8"))
QUICK = [c for c in ev.CASES if not c.long]
LONG = [c for c in ev.CASES if c.long]


def test_every_case_is_stored_and_every_stored_phrase_is_on_its_page():
    assert [c.id for c in ev.CASES] == list(STORED["cases"]), "run: python scripts/evidence.py --write --all"
    missing = [m for c in STORED["cases"].values() for m in ev.missing_quotes(c["quotes"])]
    assert not missing, "phrases of docs/evidence.json that their page lacks:\n" + "\n".join(missing)


def test_the_evidence_page_is_the_rendering_of_the_stored_figures():
    assert (ROOT / "docs" / "evidence.md").read_text(encoding="utf-8") == ev.render(STORED)


def test_the_issue_s_stale_claims_are_gone():
    """The figures the issue found stale are not quoted any more (docs/derivation.md, docs/boundary.md)."""
    derivation = ev.page_text("docs/derivation.md")
    for stale in ("56,613", "breached at 1.41 s", "at 1.14 s for 10", "saves the 10 s period"):
        assert stale not in derivation, stale
    assert "0.1 s diverged" not in ev.page_text("docs/boundary.md")
    assert "2-10x" not in ev.page_text("README.md") + ev.page_text("docs/results.md")


def test_a_changed_figure_is_caught():
    case = next(c for c in QUICK if c.id == "cross-term")
    stored = STORED["cases"][case.id]
    fresh = json.loads(json.dumps(stored))
    fresh["quotes"]["docs/derivation.md"] = [q.replace("2.9x", "3.9x") for q in stored["quotes"]["docs/derivation.md"]]
    problems = ev.compare(case.id, stored, fresh)
    assert any("not stored" in p for p in problems) and any("not on the page" in p for p in problems)


def test_a_number_within_its_tolerance_passes_and_one_beyond_it_fails():
    """One unit of the last printed digit always (a last bit can move a rounding), more only with a case's rtol."""
    assert ev.within("| ftaqc | 55,940 | 0.0140 |", "| ftaqc | 55,941 | 0.0141 |", 0.0)
    assert not ev.within("| ftaqc | 55,940 | 0.0140 |", "| ftaqc | 55,942 | 0.0140 |", 0.0)
    assert not ev.within("| ftaqc | 55,940 | 0.0140 |", "| pid | 55,940 | 0.0140 |", 0.5)  # other words
    assert ev.within("ok at 1.47 s, 68,365", "ok at 1.47 s, 68,972", 0.01)
    assert not ev.within("ok at 1.47 s, 68,365", "ok at 1.47 s, 68,972", 0.005)
    assert ev.within('"rmsvte": 0.013963669921731828', '"rmsvte": 0.013963669921731803', 1e-9)
    trig = next(c for c in ev.CASES if c.id == "trigger-sweep")
    assert trig.tolerance("| ftaqc-lag | fixed 1 | ok |") == 0.15 and trig.tolerance("| ftaqc | fixed 1 |") == 0.0


def _check(case) -> None:
    fresh = ev.run_case(case)
    problems = ev.compare(case.id, STORED["cases"].get(case.id), fresh, case.tolerance)
    assert not problems, "\n".join(problems) + "\n(python scripts/evidence.py --write, then fix the pages)"


@pytest.mark.parametrize("case", QUICK, ids=lambda c: c.id)
def test_a_fresh_run_gives_every_quoted_figure(case):
    _check(case)


@pytest.mark.long
@pytest.mark.parametrize("case", LONG, ids=lambda c: c.id)
def test_a_fresh_run_gives_every_quoted_figure_long(case):
    _check(case)
