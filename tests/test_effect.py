"""No setting without effect (issue 13, item 1): a key that has no effect under the chosen kind or backend is
refused, from a file, ``--set`` or ``--vary``, with one line naming it and what would make it act; result.json and
``blfquad show`` record nothing that did not act. The declarations (scenarios/schema.py ``applies``) are checked
to be honest: a key declared without effect changes nothing that is flown."""

from __future__ import annotations

import importlib.util
import json
import typing
from pathlib import Path

import numpy as np
import pytest
from pydantic import BaseModel
from typer.testing import CliRunner

import blfquad
from blfquad.cli import app
from blfquad.scenarios.effect import conditions, inert_paths, walk
from blfquad.scenarios.loader import ConfigError, build_config, controller_gains, preset_names

COMPILED = ("ftaqc", "ftaqc-lag", "pid", "fls-pid", "se3")


def cli(*args: str):
    return CliRunner().invoke(app, list(args))


def refusal(*args: str) -> str:
    res = cli(*args)
    assert res.exit_code == 2, (res.exit_code, res.output)
    lines = [line for line in res.output.strip().splitlines() if line]
    assert len(lines) == 1, res.output
    return lines[0]


# ---- the cases, exactly as written --------------------------------------------------------------------
def test_a_step_while_the_kind_stays_paper_is_refused(tmp_path):
    msg = refusal(
        "run", "paper", "--set", "disturbance.step=[5,0,0,0,0,0]", "--set", "disturbance.step_time_s=0.5",
        "--out", str(tmp_path / "o"),
    )  # fmt: skip
    assert "disturbance.step: has no effect with disturbance.kind = 'paper'" in msg
    assert "disturbance.kind = 'step'" in msg  # what would make it act
    assert not (tmp_path / "o").exists()


def test_wind_on_the_native_plant_is_refused(tmp_path):
    msg = refusal(
        "run", "paper", "--set", "wind.kind=constant", "--set", "wind.velocity_m_s=[20,0,0]",
        "--out", str(tmp_path / "o"),
    )  # fmt: skip
    assert "wind.kind: has no effect with plant.backend = 'native'" in msg and "plant.backend = 'rotorpy'" in msg


@pytest.mark.parametrize(
    ("sets", "key", "because"),
    [
        (["sensor.position_noise_m=0.01"], "sensor.position_noise_m", "sensor.kind = 'ideal'"),
        (["plant.rotorpy_vehicle=hummingbird"], "plant.rotorpy_vehicle", "plant.backend = 'native'"),
        (['plant.backend="rotorpy"', "plant.rot_drag=0.002"], "plant.rot_drag", "plant.backend = 'rotorpy'"),
        (['plant.backend="rotorpy"', "plant.rotor_inertia=0"], "plant.rotor_inertia", "plant.backend = 'rotorpy'"),
        (['plant.backend="rotorpy"', "plant_dt_s=0.0005"], "plant_dt_s", "plant.backend = 'rotorpy'"),
        (
            ['plant.backend="rotorpy"', "plant.trans_drag=0", 'wind.kind="constant"'],
            "wind.kind",
            "plant.trans_drag = 0",
        ),
        (['wind.velocity_m_s=[1,0,0]', 'plant.backend="rotorpy"'], "wind.velocity_m_s", "wind.kind = 'none'"),
        (["plant.rotor_fault_time_s=3"], "plant.rotor_fault_time_s", "plant.rotor_fault_index = 0"),
        (['reference.kind="hover"', "reference.radius_m=2"], "reference.radius_m", "reference.kind = 'hover'"),
        (['reference.kind="circle"', "reference.height_amp_m=1"], "reference.height_amp_m", "'circle'"),
        (["reference.points=[[0,0,0,1,0]]"], "reference.points", "reference.kind = 'paper-helix'"),
        (['disturbance.kind="none"', "disturbance.scale=2"], "disturbance.scale", "disturbance.kind = 'none'"),
        (['disturbance.kind="step"', "disturbance.gust=[1,0,0]"], "disturbance.gust", "'step'"),
        (
            ['disturbance.terms=[{kind="paper"}]', "disturbance.scale=2"],
            "disturbance.scale",
            "disturbance.terms set",
        ),
        (
            ['disturbance.terms=[{kind="paper"},{kind="step",gust=[1,0,0]}]'],
            "disturbance.terms[1].gust",
            "disturbance.terms[1].kind = 'step'",
        ),
        (['disturbance.terms=[{kind="step",scale=2}]'], "disturbance.terms[0].scale", "'step'"),
        (["quantizer.enabled=false", "quantizer.u_min=0.2"], "quantizer.u_min", "quantizer.enabled = false"),
        (["quantizer.enabled=false", 'quantizer.placement="commands"'], "quantizer.placement", "enabled = false"),
        (['boundary.kind="constant"', "boundary.alpha=3"], "boundary.alpha", "boundary.kind = 'constant'"),
        (['boundary.kind="exponential"', "boundary.adapt=false"], "boundary.adapt", "'exponential'"),
        (["boundary.adapt=false", "boundary.l=1.3"], "boundary.l", "boundary.adapt = false"),
        (['boundary.kind="constant"', 'boundary2.kind="constant"', "boundary.tc_s=2"], "boundary.tc_s", "constant"),
        (['boundary2.kind="constant"', "boundary2.adapt=true"], "boundary2.adapt", "boundary2.kind = 'constant'"),
    ],
)
def test_a_key_without_effect_is_refused_naming_it_and_what_would_make_it_act(sets, key, because):
    with pytest.raises(ConfigError) as info:
        build_config("paper", sets)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(f"{key}: has no effect with "), msg
    assert because in msg and "(it applies when " in msg, msg


def test_the_same_key_acts_once_what_it_needs_is_set():
    cfg = build_config("paper", ['disturbance.kind="step"', "disturbance.step=[5,0,0,0,0,0]"])
    assert cfg.disturbance.step[0] == 5.0
    assert build_config("paper", ['sensor.kind="mocap"', "sensor.position_noise_m=0.01"]).sensor.position_noise_m
    cfg = build_config("paper", ['plant.backend="rotorpy"', 'wind.kind="constant"', "wind.velocity_m_s=[3,0,0]"])
    assert cfg.wind.velocity_m_s == [3.0, 0.0, 0.0]
    cfg = build_config("paper", ['boundary.kind="constant"', 'boundary2.kind="exponential"', "boundary.alpha=2"])
    assert cfg.boundary.alpha == 2.0  # Phi_{i,2} takes alpha from [boundary]


def test_a_key_a_file_sets_to_its_default_while_inert_is_accepted_and_switching_a_kind_back_works(tmp_path):
    (tmp_path / "mine.toml").write_text(
        'inherit = "paper"\n[sensor]\nposition_noise_m = 0.0005\n[wind]\nkind = "none"\n'
        '[plant]\nrotorpy_vehicle = "qdrone"\n'
    )
    assert build_config(str(tmp_path / "mine.toml")).sensor.kind == "ideal"
    # mocap's keys are the defaults: the kind can be switched back without resetting them
    assert build_config("mocap", ['sensor.kind="ideal"']).sensor.kind == "ideal"
    # step-disturbance's step is not: switching its kind back names it
    with pytest.raises(ConfigError, match=r"^disturbance.step: has no effect with disturbance.kind = 'paper'"):
        build_config("step-disturbance", ['disturbance.kind="paper"'])
    reset = ["disturbance.step=[0,0,0,0,0,0]", "disturbance.step_time_s=0"]
    build_config("step-disturbance", ['disturbance.kind="paper"', *reset])


@pytest.mark.parametrize(
    ("sets", "key"),
    [
        (['sensor.kind="ideal"', "sensor.position_latency_s=0.01"], "sensor.position_latency_s"),  # its default
        (["sensor.position_noise_m=0.0005"], "sensor.position_noise_m"),  # paper flies ideal sensing
        (["wind.kind=none"], "wind.kind"),  # the native plant has no wind
        (['plant.rotorpy_vehicle="qdrone"'], "plant.rotorpy_vehicle"),
        (["disturbance={kind='paper', step=[0,0,0,0,0,0]}"], "disturbance.step"),  # a key of a table given whole
    ],
)
def test_a_key_set_explicitly_is_refused_without_effect_even_at_its_default(sets, key):
    with pytest.raises(ConfigError, match=rf"^{key}: has no effect with "):
        build_config("paper", sets)


def test_a_key_set_explicitly_at_its_default_that_acts_is_accepted():
    cfg = build_config("paper", ['sensor.kind="mocap"', "sensor.position_latency_s=0.01"])
    assert cfg.sensor.position_latency_s == 0.01


def test_a_file_and_its_inherit_chain_are_checked_like_set(tmp_path: Path):
    (tmp_path / "base.toml").write_text('inherit = "paper"\n[sensor]\nposition_noise_m = 0.002\n')
    (tmp_path / "child.toml").write_text('inherit = "base.toml"\n[sensor]\nkind = "mocap"\n')
    assert build_config(str(tmp_path / "child.toml")).sensor.position_noise_m == 0.002  # acts in the child
    with pytest.raises(ConfigError, match=r"^sensor.position_noise_m: has no effect with sensor.kind = 'ideal'"):
        build_config(str(tmp_path / "base.toml"))


def test_no_preset_carries_a_key_without_effect_not_even_at_its_default():
    for preset in preset_names():
        cfg = build_config(preset)
        inert = inert_paths(cfg)
        for owner, path, name in walk(cfg):
            key = f"{path}.{name}" if path else name
            assert not (name in owner.model_fields_set and key in inert), (preset, key, inert[key])


def test_python_configs_are_checked_too():
    from blfquad.scenarios.schema import Config

    with pytest.raises(ValueError, match="sensor.position_noise_m: has no effect"):
        Config.model_validate({"sensor": {"position_noise_m": 0.01}})


# ---- the declarations are honest: a key declared without effect changes nothing flown -------------------------
WORLDS = [
    [],
    ['reference.kind="hover"'],
    ['reference.kind="circle"'],
    ['reference.kind="waypoints"', "reference.points=[[0,0,1.5,2,0],[1,0.5,1.5,2,0.2]]"],
    ['disturbance.kind="none"'],
    ['disturbance.kind="step"'],
    ['disturbance.terms=[{kind="paper"},{kind="step"},{kind="gust"}]'],
    ["quantizer.enabled=false"],
    ["boundary.adapt=false"],
    ['boundary.kind="constant"', 'boundary2.kind="constant"'],
    ['boundary.kind="exponential"', 'boundary2.kind="exponential"'],
    ['boundary.kind="constant"', "boundary2.adapt=true"],
    ['sensor.kind="mocap"'],  # the difference estimator: the IMU's and the filter's keys change nothing
    ['sensor.kind="mocap"', 'sensor.estimator="kalman"'],  # kalman: the difference's keys change nothing
]


def perturbed(value, info):
    """Another value of a field, whatever its type (validation bypassed)."""
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return value + 1
    if isinstance(value, float):
        return value * 0.7 + 0.013
    if isinstance(value, str):
        args = typing.get_args(info.annotation)
        return next(a for a in args if a != value)
    if value is None and "float" in str(info.annotation):  # an optional number (None: derived)
        return 0.0013
    if value is None:
        return lambda t: np.zeros(12)
    if isinstance(value, list) and not value:
        return [[0.0, 0.1, 0.2, 0.3, 0.4]]
    return [perturbed(v, info) for v in value]


def set_path(cfg, path: str, name: str, value):
    """A copy of ``cfg`` with ``path.name`` replaced, without validation."""
    if not path:
        return cfg.model_copy(update={name: value})
    head, _, rest = path.partition(".")
    if "[" in head:
        field, index = head[:-1].split("[")
        items = list(getattr(cfg, field))
        items[int(index)] = set_path(items[int(index)], rest, name, value)
        return cfg.model_copy(update={field: items})
    return cfg.model_copy(update={head: set_path(getattr(cfg, head), rest, name, value)})


def packed(cfg, controller):
    from blfquad.simulation.build import pack

    p = pack(cfg, controller, controller_gains(cfg.controller, controller))
    return [p.cid, p.cp, p.cs, p.pp, p.dp, p.rp, p.x0, p.f0, p.n_ctrl, p.n_sub, p.plant_dt, p.box]


def same(a, b) -> bool:
    return all(np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y for x, y in zip(a, b, strict=True))


def flown(cfg, controller):
    """Every logged value and the summary of a flight (the compiled engine, no preflight)."""
    from blfquad.simulation.runner import fly_resolved

    res = fly_resolved(cfg, controller, controller_gains(cfg.controller, controller))
    return [res.log, res.summary]


def test_every_key_declared_without_effect_changes_nothing_flown():
    """On the native plant: each world, each key it declares without effect (at another value, set past the
    check), each compiled controller: a 0.4-s flight is the same, bit for bit. The other values are small and
    early (a step, a gust, a fault 13 ms in), so a key that did act would show."""
    checked = set()
    for world in WORLDS:
        cfg = build_config("paper", [*world, "duration_s=0.4"])
        base = {c: flown(cfg, c) for c in COMPILED}
        for owner, path, name in walk(cfg):
            key = f"{path}.{name}" if path else name
            if key not in inert_paths(cfg) or key.startswith("wind."):  # the wind acts on RotorPy only
                continue
            info = type(owner).model_fields[name]
            other = set_path(cfg, path, name, perturbed(getattr(owner, name), info))
            for c in COMPILED:
                assert same(base[c], flown(other, c)), (world, key, c)
            checked.add(key.split("[")[0] + ("[]" if "[" in key else ""))
    declared = set()
    for owner, path, name in walk(build_config("paper", WORLDS[6])):
        key = f"{path}.{name}" if path else name
        if conditions(type(owner), name):
            declared.add(key.split("[")[0] + ("[]" if "[" in key else ""))
    on_rotorpy = {"plant.rot_drag", "plant.rotor_inertia", "plant_dt_s", "plant.command_delay_s"}  # the test below
    wind = {k for k in declared if k.startswith("wind.")}
    assert declared - checked == on_rotorpy | wind, sorted(declared - checked - on_rotorpy - wind)


@pytest.mark.skipif(importlib.util.find_spec("rotorpy") is None, reason="needs the rotorpy extra")
@pytest.mark.parametrize(
    ("world", "key", "value"),
    [
        ([], "plant.rot_drag", 0.01),
        ([], "plant.rotor_inertia", 1e-4),
        ([], "plant_dt_s", 0.0005),
        ([], "plant.command_delay_s", 0.01),
        ([], "wind.velocity_m_s", [3.0, 0.0, 0.0]),  # the wind's kind is none
        (["plant.trans_drag=0", 'wind.kind="constant"'], "wind.velocity_m_s", [3.0, 0.0, 0.0]),  # aerodynamics off
        (['wind.kind="constant"'], "wind.frequency_hz", [1.0, 1.0, 1.0]),
    ],
)
def test_keys_declared_without_effect_on_rotorpy_change_nothing_flown(world, key, value):
    """RotorPy flights (pid, 30 control samples) with and without the key are the same, bit for bit. (The
    second world sets the wind kind on a plant without aerodynamics: built past the check.)"""
    from blfquad.scenarios.loader import config_from_dict, scenario_dict

    sets = ['plant.backend="rotorpy"', "duration_s=0.03", 'disturbance.kind="none"', *world]
    owner_path, _, name = key.rpartition(".")
    if "plant.trans_drag=0" in world:  # the world itself has a key without effect: set past the check
        cfg = config_from_dict(scenario_dict("paper", [s for s in sets if not s.startswith("wind.")]))
        cfg = set_path(cfg, "wind", "kind", "constant")
    else:
        cfg = config_from_dict(scenario_dict("paper", sets))
    other = set_path(cfg, owner_path, name, value)
    a, b = flown(cfg, "pid"), flown(other, "pid")
    assert a[0].shape[0] == 30 and same(a, b), key


def test_the_undeclared_keys_act_on_the_native_plant():
    """The converse sweep: in the paper world, every key without a declaration changes something packed for some
    controller (so no key silently does nothing there), apart from those that act outside the packed arrays."""
    # they act on RotorPy, on the config's resolution (follow_plant) or name the run
    acts_elsewhere = {"scenario", "plant.backend", "disturbance.terms", "controller", "seed", "nominal.follow_plant"}
    cfg = build_config("paper")
    base = {c: packed(cfg, c) for c in COMPILED}
    idle = []
    for owner, path, name in walk(cfg):
        key = f"{path}.{name}" if path else name
        if conditions(type(owner), name) or key in acts_elsewhere:
            continue
        value = getattr(owner, name)
        if isinstance(value, BaseModel):
            continue
        other = set_path(cfg, path, name, perturbed(value, type(owner).model_fields[name]))
        if all(same(base[c], packed(other, c)) for c in COMPILED):
            idle.append(key)
    assert not idle, idle


# ---- --vary ---------------------------------------------------------------------------------------------------
def test_a_varied_key_without_effect_is_refused_whatever_its_values():
    from blfquad.simulation.batch import make_spec

    with pytest.raises(ConfigError, match=r"--vary wind.velocity_m_s\[0\]=uniform:0:5: wind.velocity_m_s has no"):
        make_spec("paper", "pid", 2, ["wind.velocity_m_s[0]=uniform:0:5"], ["duration_s=0.1"])
    with pytest.raises(ConfigError, match="sensor.position_noise_m has no effect with sensor.kind = 'ideal'"):
        make_spec("paper", "pid", 2, ["sensor.position_noise_m=[0.0005]"], ["duration_s=0.1"])  # the default too
    make_spec("mocap", "pid", 2, ["sensor.position_noise_m=[0.0005, 0.001]"], ["duration_s=0.1"])


def test_a_varied_key_whose_condition_is_varied_too_is_checked_per_run(tmp_path):
    from blfquad.simulation.batch import make_spec, run_batch

    vary = ["disturbance.kind=[paper, step]", "disturbance.step_time_s=[0.05]"]
    sets = ["duration_s=0.1", "disturbance.kind='step'", "disturbance.step=[1, 0, 0, 0, 0, 0]"]  # a step to time
    run_batch(make_spec("paper", "pid", 1, vary, sets), tmp_path, figure=False)
    import csv

    with (tmp_path / "runs.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["status"] for r in rows] == ["invalid", "ok"]
    assert rows[0]["status_detail"].startswith("at disturbance.kind=paper, disturbance.step_time_s=0.05: ")
    assert "disturbance.step: has no effect with disturbance.kind = 'paper'" in rows[0]["status_detail"]


def test_a_batch_run_rechecks_the_keys_whose_condition_is_varied_and_only_those():
    from blfquad.scenarios.effect import keys_to_recheck

    base = build_config("paper")
    keys = keys_to_recheck(base, {"disturbance.kind"})
    assert {"disturbance.kind", "disturbance.step", "disturbance.step_time_s", "disturbance.gust"} <= keys
    assert "plant.mass" not in keys and not any(k.startswith("reference.") for k in keys)
    assert keys_to_recheck(base, {"plant.mass"}) >= {"plant.mass"}


def test_a_base_key_made_inert_by_a_varied_condition_makes_that_run_invalid(tmp_path):
    from blfquad.simulation.batch import make_spec, run_batch

    sets = ["duration_s=0.1", 'disturbance.kind="step"', "disturbance.step=[0.1, 0, 0, 0, 0, 0]"]
    spec = make_spec("paper", "pid", 1, ["disturbance.kind=[step, paper]"], sets)
    run_batch(spec, tmp_path, figure=False)
    import csv

    with (tmp_path / "runs.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["status"] for r in rows] == ["ok", "invalid"]
    assert "disturbance.step: has no effect with disturbance.kind = 'paper'" in rows[1]["status_detail"]


# ---- nothing recorded that did not act ---------------------------------------------------------------------
def test_result_json_records_only_the_keys_that_acted_and_both_vehicle_models(tmp_path):
    res = blfquad.simulate("paper", "pid", sets=["duration_s=0.05", "plant.mass=1.3"], log=False)
    conf = res.config
    assert "wind" not in conf and conf["sensor"] == {"kind": "ideal"}
    assert "step" not in conf["disturbance"] and "rotorpy_vehicle" not in conf["plant"]
    assert "rotor_fault_time_s" not in conf["plant"] and "alpha" not in conf["boundary"]
    assert conf["plant"]["mass"] == 1.3 and conf["nominal"]["mass"] == 1.2 and conf["nominal"]["follow_plant"] is False
    res.write(tmp_path)
    doc = json.loads((tmp_path / "result.json").read_text())
    assert doc["config"] == conf


def test_show_comments_out_what_has_no_effect_and_loads_back(tmp_path):
    import tomllib

    text = cli("show", "paper", "--set", 'disturbance.terms=[{kind="paper"},{kind="step",step=[1,0,0,0,0,0]}]')
    assert text.exit_code == 0, text.output
    lines = text.stdout.splitlines()
    assert "# rotorpy_vehicle = \"qdrone\"" in lines and "# position_noise_m = 0.0005" in lines
    assert any(line.startswith("# no effect with sensor.kind = 'ideal'") for line in lines)
    doc = tomllib.loads(text.stdout)
    step = {"kind": "step", "step": [1.0, 0, 0, 0, 0, 0], "step_time_s": 0.0}
    assert doc["disturbance"] == {"terms": [{"kind": "paper", "scale": 1.0}, step]}
    assert "wind" not in doc or not doc["wind"]
    path = tmp_path / "shown.toml"
    path.write_text(text.stdout)
    a = build_config("paper", ['disturbance.terms=[{kind="paper"},{kind="step",step=[1,0,0,0,0,0]}]'])
    assert build_config(str(path)).model_dump(exclude={"controller"}) == a.model_dump(exclude={"controller"})


def test_list_says_when_a_key_applies():
    res = cli("list")
    assert res.exit_code == 0
    text = " ".join(res.stdout.split())
    assert "applies when sensor.kind = 'mocap'" in text and "disturbance.terms[].kind" in text


def test_the_rule_is_one_mechanism_any_strict_model_can_declare():
    """A controller's gains model declares its own conditions the same way (paths within its table); the
    loader's controller_gains runs the same check."""
    from pydantic import Field
    from pydantic_core import PydanticCustomError

    from blfquad.scenarios.effect import applies, check_effect, when
    from blfquad.scenarios.fields import Strict

    class Gains(Strict):
        predictor: bool = True
        horizon_s: float = Field(0.1, json_schema_extra=applies({"predictor": [True]}))

    with pytest.raises(PydanticCustomError) as info:
        check_effect(Gains(predictor=False, horizon_s=0.2))
    assert info.value.message() == "horizon_s: has no effect with predictor = false (it applies when predictor = true)"
    check_effect(Gains(predictor=False, horizon_s=0.1))  # at its default
    check_effect(Gains(horizon_s=0.2))
    assert when(Gains, "horizon_s", "controller.x") == "applies when controller.x.predictor = true"
    with pytest.raises(TypeError):
        applies({"kind": "step"})  # a condition is a list of values


# ---- the forms the sweep needed (tests/test_effect_sweep.py) --------------------------------------------------
def test_a_per_channel_rule_and_a_key_that_never_acts():
    from pydantic import Field
    from pydantic_core import PydanticCustomError

    from blfquad.scenarios.effect import applies, check_effect, never, when
    from blfquad.scenarios.fields import Strict

    class Gains(Strict):
        certainty: list[bool] = [False, False]
        bias_gain: list[float] = Field([0.0, 0.0], json_schema_extra=applies({"certainty": {"any": [True]}}))
        bias_max: list[float] = Field(
            [5.0, 5.0], json_schema_extra=applies({"certainty": {"any": [True]}, "bias_gain": {"any_not": [0.0]}})
        )
        spare: float = Field(1.0, json_schema_extra=never("nothing reads it"))

    with pytest.raises(PydanticCustomError) as info:
        check_effect(Gains(bias_gain=[0.1, 0.0]))
    assert info.value.message() == (
        "bias_gain: has no effect with certainty = [False, False] (it applies when some entry of certainty is true)"
    )
    check_effect(Gains(certainty=[False, True], bias_gain=[0.0, 0.1], bias_max=[1.0, 1.0]))  # acts on a channel
    with pytest.raises(PydanticCustomError, match=r"^bias_max: has no effect with bias_gain = \[0.0, 0.0\]"):
        check_effect(Gains(certainty=[True, True], bias_max=[1.0, 1.0]))
    with pytest.raises(PydanticCustomError, match="^spare: has no effect: nothing reads it$"):
        check_effect(Gains(spare=2.0))
    assert when(Gains, "spare") == "never applies: nothing reads it"
    with pytest.raises(TypeError):
        applies({"certainty": {"some": [True]}})


def test_a_gain_whose_rule_names_the_config_is_refused_when_the_user_sets_it():
    """ftaqc-lag's actuator step acts with an assumed rotor lag: k3 given with nominal.motor_tau_s = 0 is refused;
    the preset's own ftaqc-lag table (actuator_filter_wn = 60, not its default) is not, as a file's table serves
    every config around it."""
    msg = refusal(
        "run", "paper", "-c", "ftaqc-lag", "--set", "duration_s=0.01", "--set", "nominal.motor_tau_s=0",
        "--set", "controller.ftaqc-lag.k3=50",
    )  # fmt: skip
    assert msg.endswith(
        "controller.ftaqc-lag.k3: has no effect with nominal.motor_tau_s = 0 (it applies when nominal.motor_tau_s "
        "is not 0)"
    ), msg
    res = blfquad.simulate("paper", "ftaqc-lag", sets=["duration_s=0.01", "nominal.motor_tau_s=0"], log=False)
    assert res.status == "ok"
    with pytest.raises(ConfigError, match=r"controller.ftaqc-lag.predictor: has no effect with nominal.sensing_del"):
        sets = ["nominal.sensing_delay_s=0", "controller.ftaqc-lag.predictor=false"]
        blfquad.simulate("paper", "ftaqc-lag", sets=sets)
