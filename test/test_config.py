"""Configuration: the paper file, overrides, and clear errors for bad input."""

import math

import pytest

from bearing_sim_ros.rig.config import Config, ConfigError, load_config, parse_overrides

from conftest import PAPER


def write(tmp_path, text, name="c.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_paper_config_has_model_md_values():
    cfg = load_config(PAPER)
    assert cfg.bearing.pitch_diameter == 0.052          # corrected from 104 mm
    assert cfg.bearing.ball_diameter == 0.0119
    assert cfg.bearing.ball_count == 8
    assert cfg.bearing.clearance == 5e-6
    assert cfg.bearing.contact_stiffness == 1.334e10
    assert cfg.rotor.shaft_stiffness == 2.5e7 and cfg.rotor.eccentricity == 1e-5
    assert (cfg.rotor.disk_mass, cfg.rotor.bearing_mass_left) == (32.1, 4.0)
    assert (cfg.rotor.disk_damping, cfg.rotor.bearing_damping) == (2100.0, 1050.0)
    assert (cfg.fault.type, cfg.fault.bearing, cfg.fault.diameter) == ("inner", "right", 5e-4)
    assert cfg.fault.angle_mode == "paper"
    assert cfg.speed.initial == 300.0
    assert cfg.sampling.rate == 48000 and cfg.sampling.block_size == 960
    assert cfg.sensor.noise_stddev == 0.0


def test_every_design_group_and_sensor_keys_exist():
    flat = Config().flat()
    for key in ("rotor.disk_mass", "bearing.inner_race_diameter", "fault.angle_mode",
                "fault.start_angle", "speed.max_acceleration", "sampling.block_rate",
                "sensor.noise_stddev", "sensor.seed"):
        assert key in flat


def test_yaml_round_trip(tmp_path):
    cfg = load_config(PAPER, {"fault.diameter": 7e-4, "speed.initial": 250})
    again = load_config(write(tmp_path, cfg.to_yaml()))
    assert again == cfg


def test_plain_mapping_and_flat_dotted_keys_accepted(tmp_path):
    cfg = load_config(write(tmp_path, "rotor: {disk_mass: 30}\nspeed.initial: 100\n"))
    assert cfg.rotor.disk_mass == 30.0 and cfg.speed.initial == 100.0


def test_overrides_parse_yaml_scalars():
    o = parse_overrides(["fault.diameter=1e-3", "fault.type=outer", "sensor.seed=3"])
    assert o == {"fault.diameter": "1e-3", "fault.type": "outer", "sensor.seed": 3}
    cfg = load_config(PAPER, o)
    assert cfg.fault.diameter == 1e-3 and cfg.fault.type == "outer"


def test_malformed_yaml_names_file_and_line(tmp_path):
    p = write(tmp_path, "/**:\n  ros__parameters:\n    rotor: {disk_mass: 3\n    bad: [\n")
    with pytest.raises(ConfigError, match=r"c\.yaml: malformed YAML at line \d+"):
        load_config(p)


def test_unknown_key_suggests_the_closest(tmp_path):
    p = write(tmp_path, "/**:\n  ros__parameters:\n    rotor: {disk_mas: 3.0}\n")
    with pytest.raises(ConfigError, match="unknown key 'rotor.disk_mas'; did you mean "
                                          "'rotor.disk_mass'"):
        load_config(p)
    with pytest.raises(ConfigError, match="unknown key 'flt.type'"):
        load_config(None, {"flt.type": "inner"})


@pytest.mark.parametrize("key,value,message", [
    ("rotor.disk_mass", -1.0, r"rotor.disk_mass = -1.0: must be > 0 kg"),
    ("rotor.disk_mass", "heavy", r"rotor.disk_mass = 'heavy': expected float"),
    ("rotor.shaft_stiffness", math.nan, r"rotor.shaft_stiffness = nan: must be > 0 N/m"),
    ("bearing.clearance", 0.01, r"bearing.clearance = 0.01: must be >= -2e-05 m and <= 0.001 m"),
    ("bearing.ball_count", 2.5, r"bearing.ball_count = 2.5: expected int"),
    ("bearing.ball_diameter", 0.06, r"bearing.ball_diameter = 0.06: must be < "
                                    r"bearing.pitch_diameter"),
    ("bearing.ball_count", 20, r"20 balls of 0.0119 m do not fit"),
    ("fault.type", "crack", r"fault.type = 'crack': one of none, inner, outer, ball"),
    ("fault.diameter", 0.02, r"fault.diameter = 0.02: must be < bearing.ball_diameter"),
    ("speed.initial", 2000.0, r"speed.initial = 2000.0: must be <= speed.max"),
    ("sampling.rate", 5000, r"sampling.rate = 5000: must be >= 10000 Hz"),
    ("sampling.block_rate", 70.0, r"sampling.block_rate = 70.0: must divide sampling.rate"),
    ("publish_clock", "yes", r"publish_clock = 'yes': expected bool"),
])
def test_bad_values_name_key_value_and_range(key, value, message):
    with pytest.raises(ConfigError, match=message):
        load_config(PAPER, {key: value})


def test_bad_file_is_reported_not_raised_raw(tmp_path):
    with pytest.raises(ConfigError, match="cannot read config"):
        load_config(tmp_path / "missing.yaml")
    with pytest.raises(ConfigError, match="expected a mapping"):
        load_config(write(tmp_path, "- 1\n- 2\n"))
