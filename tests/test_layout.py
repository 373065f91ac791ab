"""Flat-array layouts declared once (blfquad/layout.py): offsets, the import-time check, pack and unpack."""

from __future__ import annotations

import numpy as np
import pytest

from blfquad.control import ftaqc, ftaqc_lag, pid, se3
from blfquad.layout import Layout

L = Layout("T_", 10, [("A", 3, "three"), ("B", 1, "one"), ("C", 2)], size="T_SIZE")


def test_offsets_follow_the_declaration():
    assert L.offsets() == (10, 13, 14, 16) and L.end == 16 and L.offset("C") == 14


def test_check_catches_a_wrong_a_stray_and_a_missing_constant():
    good = {"T_A": 10, "T_B": 13, "T_C": 14, "T_SIZE": 16}
    L.check(good)
    with pytest.raises(AssertionError, match="T_B = 12"):
        L.check({**good, "T_B": 12})
    with pytest.raises(AssertionError, match="no field"):
        L.check({**good, "T_D": 20})
    with pytest.raises(AssertionError, match="T_SIZE"):
        L.check({k: v for k, v in good.items() if k != "T_SIZE"})


def test_pack_and_unpack_round_trip_and_refuse_bad_fields():
    arr = L.pack(np.zeros(L.end), A=[1, 2, 3], B=4.0, C=(5, 6))
    got = L.unpack(arr)
    assert got["B"] == 4.0 and list(got["A"]) == [1, 2, 3] and list(got["C"]) == [5, 6]
    with pytest.raises(ValueError, match="has 3 values, got 2"):
        L.pack(np.zeros(L.end), A=[1, 2])
    with pytest.raises(ValueError, match="no field 'Z'"):
        L.pack(np.zeros(L.end), Z=1)
    with pytest.raises(ValueError, match="declared twice"):
        Layout("T_", 0, [("A", 1), ("A", 1)], size="T_SIZE")


@pytest.mark.parametrize(
    ("module", "names"),
    [(ftaqc, ("PARAMS", "STATE")), (ftaqc_lag, ("PARAMS", "STATE")), (pid, ("PARAMS", "FUZZY_PARAMS", "STATE")),
     (se3, ("PARAMS",))],  # fmt: skip
)
def test_the_controllers_blocks_are_layouts_checked_against_their_constants(module, names):
    for name in names:
        layout = getattr(module, name)
        layout.check(vars(module))
        assert layout.table().count("\n") == len(layout.names) + 2


def test_the_blocks_follow_each_other_without_gaps():
    assert ftaqc.PARAMS.start == ftaqc.H_SIZE and ftaqc_lag.PARAMS.start == ftaqc.CP_SIZE
    assert ftaqc.STATE.start == ftaqc.S_SIZE and ftaqc_lag.STATE.start == ftaqc.CS_SIZE
    assert pid.FUZZY_PARAMS.start == pid.CP_SIZE


def test_the_plant_and_block_layouts_nest():
    from blfquad.control import boundary, command_filter
    from blfquad.plant import params, sensing

    assert params.P_SIZE - params.P_SENS == sensing.SP_SIZE  # the sensor block inside the vehicle's
    for layout in (boundary.PARAMS, boundary.STATE, command_filter.STATE, params.PARAMS, sensing.PARAMS):
        assert layout.start == 0 and layout.end == sum(layout.sizes.values())


def test_the_common_header_the_output_the_log_and_the_summary_are_layouts():
    from blfquad.control import common
    from blfquad.simulation import engine

    for module, names in ((common, ("HEADER", "STATE_HEADER", "OUTPUT")), (engine, ("LOG", "SUMMARY"))):
        for name in names:
            getattr(module, name).check(vars(module))
    assert common.HEADER.sizes["VEH"] == common.P_SIZE and engine.LOG.sizes["OUT"] == common.OUT_SIZE


def _package_layouts() -> dict[str, Layout]:
    """Every Layout a module of the package declares (by module.name), the CLI's entry point aside."""
    import importlib
    import pkgutil

    import blfquad

    found: dict[int, tuple[str, Layout]] = {}
    for info in pkgutil.walk_packages(blfquad.__path__, "blfquad."):
        if info.name.endswith("__main__"):
            continue  # the CLI would run
        try:
            mod = importlib.import_module(info.name)
        except ImportError:  # an optional extra (RotorPy, gymnasium, dask) that is not installed
            continue
        for name, value in vars(mod).items():
            if isinstance(value, Layout):
                found.setdefault(id(value), (f"{info.name}.{name}", value))
    return dict(found.values())


def test_every_layout_field_of_the_package_has_its_unit():
    """A field's description names its unit in brackets after a space: [s], [m/s^2], [1] for a pure number or a
    flag, [FP_* units] for a nested block (issue 25)."""
    import re

    layouts = _package_layouts()
    assert {"blfquad.vectors.STATE", "blfquad.vectors.REFERENCE", "blfquad.simulation.engine.BOOK"} <= set(layouts)
    missing = [
        f"{where}: {lay.prefix}{n} ({lay.descriptions[n]!r})"
        for where, lay in layouts.items()
        for n in lay.names
        if not re.search(r"(^|\s)\[[^\]]+\]", lay.descriptions[n])
    ]
    assert not missing, missing
