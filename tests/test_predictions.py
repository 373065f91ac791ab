"""Predictions are committed before the flights that check them (docs/predictions/): in the repository's history,
the commit that added each predictions file is an ancestor of the commit that added its results."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAIRS = [
    ("docs/predictions/2026-12-22-actuation.md", "docs/predictions/2026-12-22-actuation-results.md"),
    ("docs/predictions/2026-12-22-tilt.md", "docs/predictions/2026-12-22-tilt-results.md"),
]


def _git(*args: str) -> str:
    return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, check=True).stdout.strip()


def _added_in(path: str) -> str:
    """The commit that first added ``path`` (empty when it is not in the history)."""
    out = _git("log", "--diff-filter=A", "--format=%H", "--", path)
    return out.splitlines()[-1] if out else ""


@pytest.mark.parametrize("predictions, results", PAIRS)
def test_the_predictions_were_committed_before_their_results(predictions, results):
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    if _git("rev-parse", "--is-shallow-repository") == "true":
        pytest.skip("a shallow clone has no history to check")
    assert (ROOT / predictions).exists() and (ROOT / results).exists()
    p, r = _added_in(predictions), _added_in(results)
    assert p, f"{predictions} is not committed"
    assert r, f"{results} is not committed"
    assert p != r, "the predictions and their results came in one commit"
    ancestor = subprocess.run(["git", "merge-base", "--is-ancestor", p, r], cwd=ROOT).returncode == 0
    assert ancestor, f"{predictions} ({p[:8]}) was not committed before {results} ({r[:8]})"
