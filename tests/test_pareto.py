"""scripts/pareto.py's front (docs/results.md, the fair comparison on one budget): dominance on three objectives
(position RMSVTE and U_1 std lower, raw margin higher), and on the first two alone."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _pareto():
    spec = importlib.util.spec_from_file_location("pareto", ROOT / "scripts" / "pareto.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _p(pos, u1, margin, ok=True, name=""):
    return {"pos": pos, "u1_std": u1, "margin": margin, "ok": ok, "name": name}


def test_the_front_keeps_exactly_the_non_dominated_ok_trials():
    m = _pareto()
    a = _p(0.02, 1.0, 0.5, name="a")  # most accurate
    b = _p(0.04, 0.25, 0.1, name="b")  # smoothest
    c = _p(0.05, 0.30, 0.05, name="c")  # worse than b on all three: dominated
    d = _p(0.06, 0.9, 0.8, name="d")  # the best margin: on the 3-objective front only
    e = _p(0.01, 0.1, 0.9, ok=False, name="e")  # would dominate everything, but is not ok
    points = [a, b, c, d, e]
    assert {p["name"] for p in m.front(points)} == {"a", "b", "d"}
    assert {p["name"] for p in m.front(points, margin=False)} == {"a", "b"}
    assert m.dominates(b, c) and not m.dominates(c, b) and not m.dominates(a, a)


def test_the_summary_counts_each_controllers_trials_on_the_fronts():
    m = _pareto()
    runs = {"x": [_p(0.02, 1.0, 0.5), _p(0.05, 0.30, 0.05)], "y": [_p(0.04, 0.25, 0.1), _p(0.06, 0.9, 0.8, ok=False)]}
    s = m.summary(runs)
    assert s["rows"]["x"]["on_front"] == 1 and s["rows"]["y"]["on_front"] == 1
    assert s["rows"]["y"]["ok"] == 1 and s["rows"]["y"]["best_margin"] == 0.1
    assert s["front_size"] == 2 and s["front_size_2"] == 2
