"""ftaqc-lag's theorem on Omega_c (docs/actuation.md): its explicit constants against a hand computation from the
preset's gains, and the generated page (docs/actuation-theorem-numbers.md) against a fresh run of its script."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _script():
    spec = importlib.util.spec_from_file_location("actuation_theorem", ROOT / "scripts" / "actuation_theorem.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_constants_of_the_preset_by_hand():
    """paper.toml's ftaqc-lag: k_1 = k_2 = 2 on roll and pitch give c_0 = 4; delta_max = 10, 10, 0.1 x 4; the
    quantizer's u_min = 0.1 under shares of 1/6 (x, y, z) and 1/4 (attitude) with k_d = 1; floor 0.05."""
    c = _script().constants("paper", "ftaqc-lag", [])
    assert c["c0"] == pytest.approx(4.0)
    quant = 3 * 0.01 / (4 * (1 / 6)) + 3 * 0.01 / (4 * (1 / 4))
    assert c["C_expl"] == pytest.approx(10 + 10 + 4 * 0.1 + quant)
    assert c["c_floor"] == pytest.approx(0.5 * math.log(20.0))
    assert not c["holds"]  # 4 * 1.498 < 20.5: the preset is outside the theorem
    kappa = (1 - 0.9) / (1 + 0.9)
    z = next(r for r in c["rows"] if r["channel"] == "z")
    assert z["relay |Delta|"] == pytest.approx(0.7 * math.sqrt((1 - kappa) * 0.1 / 0.001))
    assert 9.81 > z["relay |Delta|"]  # gravity alone puts eq. 37 past K h = 1 on z
    # the actuator step: k_3 - 3 / (2 (1/6) k_d) for the thrust, k_3 - 1 / (2 (1/4) k_d) for each attitude input
    assert c["k3_rates"]["U_1"] == pytest.approx(25 - 9) and c["k3_rates"]["u_5"] == pytest.approx(25 - 2)


def test_lowering_delta_max_on_x_y_meets_the_necessary_condition():
    c = _script().constants("paper", "ftaqc-lag", ["controller.ftaqc-lag.delta_max=[0.1,0.1,0.1,0.1,0.1,0.1]"])
    assert c["holds"] and c["c_min"] == pytest.approx(c["C_expl"] / 4.0)
    assert c["z_bound_at_c_min"] == pytest.approx(math.sqrt(1 - math.exp(-2 * c["c_min"])))


def test_the_generated_page_is_todays():
    mod = _script()
    cols = {label: mod.constants("paper", ctrl, sets) for label, (ctrl, sets) in mod.COLUMNS.items()}
    assert (ROOT / "docs" / "actuation-theorem-numbers.md").read_text() == mod.markdown("paper", cols) + "\n"
