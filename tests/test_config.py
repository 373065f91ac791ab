"""The config contract (docs/scenarios.md): presets, TOML files and --set overrides resolve into a validated Config;
every bad input raises ConfigError with a one-line message that names the key."""

from __future__ import annotations

import pytest

from blfquad.scenarios.loader import ConfigError, build_config, controller_gains, preset_names


def error_of(scenario="paper", sets=(), controller=None) -> str:
    """The ConfigError message of building (and, with ``controller``, resolving gains for) a config."""
    with pytest.raises(ConfigError) as info:
        cfg = build_config(scenario, list(sets))
        if controller is not None:
            controller_gains(cfg.controller, controller)
    msg = str(info.value)
    assert msg and "\n" not in msg, f"not one line: {msg!r}"
    assert "Traceback" not in msg
    return msg


# ---- good input ------------------------------------------------------------------------------------------------
def test_presets_include_paper_and_paper_verbatim():
    assert {"paper", "paper-verbatim"} <= set(preset_names())


def test_paper_preset_resolves_to_section4_settings():
    cfg = build_config("paper")
    assert cfg.scenario == "paper"
    assert cfg.reference.kind == "paper-helix" and cfg.reference.period_s == 30.0
    assert cfg.disturbance.kind == "paper" and cfg.disturbance.scale == 1.0
    assert cfg.plant.mass == 1.2 and cfg.quantizer.rho == 0.9


def test_set_plant_mass_overrides_the_vehicle_mass():
    assert build_config("paper", ["plant.mass=1.4"]).plant.mass == 1.4


def test_set_reference_period_overrides_the_period():
    assert build_config("paper", ["reference.period_s=20"]).reference.period_s == 20.0


def test_set_controller_k1_changes_ftaqc_k1_in_the_resolved_gains():
    default = controller_gains(build_config("paper").controller, "ftaqc").k1
    cfg = build_config("paper", ["controller.k1=[4,3,3,2,2,1.5]"])
    assert controller_gains(cfg.controller, "ftaqc").k1 == [4.0, 3.0, 3.0, 2.0, 2.0, 1.5] != default


def test_set_controller_k1_as_in_the_cli_docs_is_accepted():
    cfg = build_config("paper", ["controller.k1=[3,3,3,2,2,1.5]"])
    assert controller_gains(cfg.controller, "ftaqc").k1 == [3.0, 3.0, 3.0, 2.0, 2.0, 1.5]


def test_flat_controller_keys_override_the_preset_controller_table():
    cfg = build_config("paper", ["controller.ftaqc.k2=[1,1,1,1,1,1]", "controller.k2=[5,5,5,5,5,5]"])
    assert controller_gains(cfg.controller, "ftaqc").k2 == [5.0] * 6


def test_preset_controller_table_is_used_for_its_controller():
    cfg = build_config("paper", ["controller.pid.i_limit=3.5"])
    assert controller_gains(cfg.controller, "pid").i_limit == 3.5


def test_a_bare_word_set_value_is_taken_as_a_string():
    assert build_config("paper", ["reference.kind=circle"]).reference.kind == "circle"


def test_seed_argument_overrides_the_config_seed():
    assert build_config("paper", ["seed=3"], seed=7).seed == 7


def test_a_toml_file_scenario_is_read_and_named_after_its_stem(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text('duration_s = 5.0\n[reference]\nkind = "circle"\nradius_m = 2.0\n')
    cfg = build_config(str(path), ["reference.radius_m=2.5"])
    assert cfg.scenario == "mine" and cfg.duration_s == 5.0
    assert cfg.reference.kind == "circle" and cfg.reference.radius_m == 2.5


def test_a_toml_file_can_inherit_a_preset(tmp_path):
    path = tmp_path / "heavy.toml"
    path.write_text('inherit = "paper"\n[plant]\nmass = 1.5\n')
    cfg = build_config(str(path))
    assert cfg.plant.mass == 1.5 and cfg.reference.period_s == 30.0
    assert controller_gains(cfg.controller, "ftaqc").filter_wn == [30.0] * 6  # the paper preset's gains


# ---- bad keys --------------------------------------------------------------------------------------------------
def test_unknown_top_level_key_is_named_with_the_nearest_valid_key():
    msg = error_of(sets=["durations=1"])
    assert msg.startswith("durations") and "unknown key" in msg and "duration_s" in msg


def test_unknown_nested_key_is_named_with_the_nearest_valid_key():
    msg = error_of(sets=["plant.mas=1.3"])
    assert msg.startswith("plant.mas:") and "plant.mass" in msg


def test_unknown_key_in_the_nominal_vehicle_is_named():
    assert error_of(sets=["nominal.jxxx=0.01"]).startswith("nominal.jxxx:")


def test_unknown_key_in_a_toml_file_is_named(tmp_path):
    path = tmp_path / "typo.toml"
    path.write_text("[quantizer]\nrhoo = 0.9\n")
    msg = error_of(str(path))
    assert msg.startswith("quantizer.rhoo:") and "quantizer.rho" in msg


def test_unknown_controller_gain_is_named():
    msg = error_of(sets=["controller.k9=[1,1,1,1,1,1]"], controller="ftaqc")
    assert msg.startswith("controller.k9:") and "unknown" in msg


def test_unknown_controller_table_is_named_with_the_nearest_controller():
    msg = error_of(sets=["controller.ftaqq.k1=[1,1,1,1,1,1]"], controller="ftaqc")
    assert msg.startswith("controller.ftaqq:") and "controller.ftaqc" in msg


# ---- bad values ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("item", "key"),
    [
        ("plant.mass='heavy'", "plant.mass"),
        ("plant.mass=abc", "plant.mass"),
        ("quantizer.enabled=3", "quantizer.enabled"),
        ("initial.position=[1, 2]", "initial.position"),
        ("reference.kind='spiral'", "reference.kind"),
        ("seed=1.5", "seed"),
        ("plant=3", "plant"),
    ],
)
def test_wrong_type_is_refused_naming_the_key(item, key):
    assert error_of(sets=[item]).startswith(f"{key}:")


@pytest.mark.parametrize(
    ("item", "key"),
    [("duration_s=true", "duration_s"), ("plant.mass=true", "plant.mass"), ("quantizer.enabled='yes'", "enabled")],
)
def test_boolean_for_a_number_or_string_for_a_boolean_is_refused(item, key):
    assert key in error_of(sets=[item])


@pytest.mark.parametrize(
    ("item", "key", "words"),
    [
        ("plant.mass=-1", "plant.mass", "greater than 0"),
        ("plant.mass=0", "plant.mass", "greater than 0"),
        ("quantizer.rho=1.5", "quantizer.rho", "less than 1"),
        ("quantizer.rho=0", "quantizer.rho", "greater than 0"),
        ("boundary.l=0.9", "boundary.l", "greater than 1"),
        ("reference.period_s=0", "reference.period_s", "greater than 0"),
        ("seed=-1", "seed", "greater than or equal to 0"),
        ("controller.k1=[1,2,3]", "controller.k1", "at least 6"),
        ("controller.k1=[1,1,1,1,1,-1]", "controller.k1", "greater than 0"),
    ],
)
def test_out_of_range_value_is_refused_naming_the_key(item, key, words):
    msg = error_of(sets=[item], controller="ftaqc")
    assert msg.startswith(f"{key}") and words in msg


@pytest.mark.parametrize("mu0", ["0.7", "0.5"])
def test_boundary_mu0_not_above_mue_is_refused(mu0):
    msg = error_of(sets=[f"boundary.mu0={mu0}"])
    assert msg.startswith("boundary:") and "mu0 > mue" in msg


def test_boundary2_mu0_not_above_mue_is_refused():
    assert error_of(sets=["boundary2.mu0=0.6"]).startswith("boundary2:")


@pytest.mark.parametrize("dt", ["0.0015", "0.0005"])
def test_control_step_that_is_not_a_whole_multiple_of_the_plant_step_is_refused(dt):
    msg = error_of(sets=[f"control_dt_s={dt}"])
    assert "control_dt_s" in msg and "plant_dt_s" in msg and "multiple" in msg


def test_control_step_that_is_a_whole_multiple_of_the_plant_step_is_accepted():
    cfg = build_config("paper", ["control_dt_s=0.005", "plant_dt_s=0.0005"])
    assert cfg.control_dt_s == 0.005 and cfg.plant_dt_s == 0.0005


def test_rotor_thrust_too_small_to_hover_is_refused():
    msg = error_of(sets=["plant.rotor_thrust_max=2.0"])
    assert msg.startswith("plant:") and "rotor_thrust_max" in msg


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "+inf", "1e400"])
def test_non_finite_number_is_refused_naming_the_key(value):
    msg = error_of(sets=[f"plant.mass={value}"])
    assert "plant.mass" in msg and "finite" in msg


def test_non_finite_number_inside_a_list_is_refused_naming_the_element():
    msg = error_of(sets=["initial.position=[0, nan, 2]"])
    assert "initial.position[1]" in msg and "finite" in msg


def test_non_finite_number_in_a_toml_file_is_refused(tmp_path):
    path = tmp_path / "nan.toml"
    path.write_text("[disturbance]\nscale = nan\n")
    msg = error_of(str(path))
    assert "disturbance.scale" in msg and "finite" in msg


def test_non_finite_controller_gain_is_refused():
    msg = error_of(sets=["controller.k1=[inf,1,1,1,1,1]"])
    assert "controller.k1[0]" in msg and "finite" in msg


def test_bad_value_in_a_controller_table_is_named_with_its_table():
    msg = error_of(sets=["controller.pid.kp=[1,2]"], controller="pid")
    assert msg.startswith("controller.pid.kp:") and "at least 6" in msg


def test_bad_table_gain_is_named_with_its_table_even_when_a_flat_gain_is_also_bad():
    msg = error_of(sets=["controller.pid.kp=[1,2]", "controller.ki=[1]"], controller="pid")
    assert msg.startswith("controller.pid.kp:")  # got "controller.kp: ...", a key the user never wrote


# ---- bad files, names and --set syntax -------------------------------------------------------------------------
def test_malformed_toml_file_is_refused_naming_the_file(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("[plant\nmass = 1.2\n")
    msg = error_of(str(path))
    assert str(path) in msg and "malformed TOML" in msg


def test_missing_toml_file_is_refused_naming_the_file(tmp_path):
    path = tmp_path / "absent.toml"
    msg = error_of(str(path))
    assert str(path) in msg and "not found" in msg


def test_a_folder_as_scenario_is_refused(tmp_path):
    assert "not a file" in error_of(str(tmp_path))


def test_a_file_that_inherits_an_unknown_preset_is_refused(tmp_path):
    path = tmp_path / "child.toml"
    path.write_text('inherit = "papr"\n')
    assert error_of(str(path)).startswith("inherit:")


def test_an_unknown_inherited_preset_gets_the_nearest_preset_name(tmp_path):
    path = tmp_path / "child.toml"
    path.write_text('inherit = "papr"\n')
    msg = error_of(str(path))
    assert "'papr'" in msg and "did you mean 'paper'?" in msg and "paper-verbatim" in msg


def test_a_file_can_inherit_a_file_given_relative_to_itself(tmp_path, monkeypatch):
    (tmp_path / "shared").mkdir()
    (tmp_path / "shared" / "base.toml").write_text('inherit = "paper"\nduration_s = 2.0\n[plant]\nmass = 1.3\n')
    (tmp_path / "studies").mkdir()
    (tmp_path / "studies" / "child.toml").write_text('inherit = "../shared/base.toml"\n[plant]\nrot_drag = 0.002\n')
    monkeypatch.chdir(tmp_path / "shared")  # not the child's folder: the path is relative to the child
    cfg = build_config(str(tmp_path / "studies" / "child.toml"))
    assert cfg.scenario == "child" and cfg.duration_s == 2.0
    assert cfg.plant.mass == 1.3 and cfg.plant.rot_drag == 0.002
    assert cfg.reference.kind == "paper-helix"  # and the preset under the base


def test_an_inherited_file_that_is_missing_is_named(tmp_path):
    path = tmp_path / "child.toml"
    path.write_text('inherit = "base.toml"\n')
    msg = error_of(str(path))
    assert msg.startswith("inherit:") and "base.toml" in msg and "not found" in msg


def test_an_inherit_cycle_is_refused_with_its_chain(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "a.toml").write_text('inherit = "b.toml"\n')
    (tmp_path / "b.toml").write_text('inherit = "a.toml"\n')
    msg = error_of("a.toml")
    assert msg.startswith("inherit:") and "a.toml -> b.toml -> a.toml" in msg


def test_a_file_that_inherits_itself_is_refused(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "self.toml").write_text('inherit = "self.toml"\n')
    msg = error_of("self.toml")
    assert msg.startswith("inherit:") and "self.toml -> self.toml" in msg


def test_a_scenario_file_that_is_not_utf8_is_refused_saying_it_must_be_utf8(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes('inherit = "paper"\n# vitesse réglée\nduration_s = 1.0\n'.encode("latin-1"))
    msg = error_of(str(path))
    assert str(path) in msg and "UTF-8" in msg and "UnicodeDecodeError" not in msg


def test_an_inherited_file_that_is_not_utf8_is_refused_naming_it(tmp_path):
    (tmp_path / "base.toml").write_bytes("duration_s = 1.0 # réglé\n".encode("latin-1"))
    (tmp_path / "child.toml").write_text('inherit = "base.toml"\n')
    msg = error_of(str(tmp_path / "child.toml"))
    assert "base.toml" in msg and "UTF-8" in msg


def test_unknown_preset_is_refused_naming_it_and_the_presets():
    msg = error_of("papr")
    assert "'papr'" in msg and "paper" in msg and "did you mean 'paper'" in msg


def test_unknown_controller_is_refused_naming_it_and_the_choices():
    with pytest.raises(ConfigError) as info:
        controller_gains(build_config("paper").controller, "ftaqx")
    msg = str(info.value)
    assert "'ftaqx'" in msg and "ftaqc" in msg and "pid" in msg and "\n" not in msg


def test_set_without_equals_sign_is_refused():
    msg = error_of(sets=["duration_s"])
    assert "duration_s" in msg and "KEY=VALUE" in msg


@pytest.mark.parametrize("item", ["=3", "plant..mass=1"])
def test_set_with_an_empty_key_is_refused(item):
    assert "empty key" in error_of(sets=[item])


@pytest.mark.parametrize("value", ["[1", "1.2.3", "{a=", "'unterminated"])
def test_set_value_that_is_not_toml_is_refused(value):
    msg = error_of(sets=[f"plant.mass={value}"])
    assert msg.startswith(f"--set plant.mass={value}: not a TOML value"), msg  # the key named, then the value


def test_set_through_a_value_that_is_not_a_table_is_refused():
    msg = error_of(sets=["duration_s.x=1"])
    assert msg.startswith("--set duration_s.x") and "not a table" in msg


# ---- the derived defaults: Config.model_validate resolves them, for run, batch and Python alike ----------------
def test_the_nominal_model_is_what_nominal_declares_and_follows_the_plant_only_when_told():
    from blfquad.scenarios.schema import ASSUMED_KEYS, Config

    # issue 13: a partial [nominal] used to start from [plant], and no [nominal] meant the plant itself
    raw = {"plant": {"mass": 1.4, "jzz": 0.02, "motor_tau_s": 0.02}, "nominal": {"jxx": 0.012}}
    cfg = Config.model_validate(raw)
    assert (cfg.nominal.mass, cfg.nominal.jzz, cfg.nominal.jxx) == (1.2, 0.015, 0.012)  # Table 1 where left out
    assert Config.model_validate({"plant": {"mass": 1.4}}).nominal.mass == 1.2
    raw["nominal"]["follow_plant"] = True
    cfg = Config.model_validate(raw)
    assert (cfg.nominal.mass, cfg.nominal.jzz, cfg.nominal.jxx) == (1.4, 0.02, 0.012)
    assert all(getattr(cfg.nominal, k) == 0.0 for k in ASSUMED_KEYS)  # the lag is assumed, never copied
    assert raw["nominal"] == {"jxx": 0.012, "follow_plant": True}  # the table given is left as it was
    assert build_config("paper", ["plant.mass=1.4"]).nominal.mass == 1.2  # --set on [plant] leaves the model
    cfg = build_config("paper", ["plant.mass=1.4", "nominal.follow_plant=true"])
    assert cfg.nominal.mass == 1.4 and cfg.nominal.motor_tau_s == 0.045
    assert build_config("rotor-saturation").nominal.rotor_thrust_max == 3.6  # the preset declares it


def test_a_start_left_out_is_on_the_reference_and_level_with_its_yaw():
    from blfquad.scenarios.reference import reference_at
    from blfquad.scenarios.schema import Config, InitialConfig

    given = InitialConfig(velocity=[0.1, 0.0, 0.0])
    cfg = Config.model_validate({"reference": {"kind": "circle", "radius_m": 2.0}, "initial": given})
    ref = reference_at(cfg.reference)
    assert cfg.initial.position == [float(v) for v in ref[0:3]] and cfg.initial.euler == [0.0, 0.0, float(ref[9])]
    assert cfg.initial.velocity == [0.1, 0.0, 0.0]
    assert given.position is None and given.euler is None  # a new [initial] table: the one given is untouched
    kept = Config.model_validate({"initial": {"position": [1.0, 2.0, 3.0]}}).initial
    assert kept.position == [1.0, 2.0, 3.0] and kept.euler is not None


def test_build_config_is_config_model_validate_of_the_scenario_table():
    from blfquad.scenarios.loader import scenario_dict
    from blfquad.scenarios.schema import Config

    sets = ["nominal.jxx=0.012", "plant.mass=1.3", "reference.kind=circle"]
    raw = scenario_dict("paper", sets)
    assert "position" not in raw.get("initial", {})
    assert build_config("paper", sets) == Config.model_validate(raw)
