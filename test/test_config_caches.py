"""Config.to_yaml's caches: bounded, keyed so that nothing stale comes back, and an
unexpected dump named with its start; its own text for numbers, equal to PyYAML's."""

from __future__ import annotations

import dataclasses
import struct
import sys

import numpy as np
import pytest
import yaml

from bearing_sim_ros.rig import config as cfgmod
from bearing_sim_ros.rig.config import Config, ConfigError


@pytest.fixture
def empty_caches(monkeypatch):
    monkeypatch.setattr(cfgmod, "_ENTRY_TEXT", {})
    monkeypatch.setattr(cfgmod, "_GROUP_TEXT", {})
    monkeypatch.setattr(cfgmod, "_KEY_TEXT", {})


def test_the_entry_cache_holds_8193_entries_then_starts_again(empty_caches):
    for i in range(8193):
        cfgmod._entry_yaml("fault", "type", f"kind{i}")
    assert len(cfgmod._ENTRY_TEXT) == 8193
    assert cfgmod._entry_yaml("fault", "type", "outer") == "      type: outer\n"
    assert len(cfgmod._ENTRY_TEXT) == 1


def test_numbers_are_written_without_the_entry_cache(empty_caches):
    for i in range(100):
        assert cfgmod._entry_yaml("sensor", "noise_stddev", i * 1e-3) == \
            f"      noise_stddev: {i * 1e-3!r}\n"
    # The one dump: the key's own text, read off the string "0".
    assert list(cfgmod._ENTRY_TEXT) == [("sensor", "noise_stddev", "'0'")]
    assert cfgmod._KEY_TEXT == {("sensor", "noise_stddev"): "      noise_stddev: "}


def _dump(group, key, value):
    params = {group: {key: value}} if group else {key: value}
    return yaml.dump({"/**": {"ros__parameters": params}}, Dumper=cfgmod._DUMPER,
                     sort_keys=False)


def _awkward_numbers():
    """Floats of every size and shape of repr, and ints and bools, some 10,000 values."""
    rng = np.random.default_rng(7)
    floats = [0.0, -0.0, float("inf"), float("-inf"), float("nan"), 5e-324, -5e-324,
              2.2250738585072014e-308, sys.float_info.max, -sys.float_info.max, 1e16, 1e17,
              1e-5, 1e-4, 0.1, 0.5, 1.0, 123456789012345678.0, 1.5e300, 9.999999999999999e15]
    floats += [float(f"1e{e}") for e in range(-330, 310)]
    floats += [-3.0 * float(f"1e{e}") for e in range(-300, 300)]
    floats += list(rng.uniform(-1, 1, 2000) * 10.0 ** rng.integers(-300, 300, 2000).astype(float))
    # Raw bit patterns: any double at all, subnormals and nans with payloads included.
    bits = rng.integers(0, 2 ** 63, 4000, dtype=np.uint64) | \
        (rng.integers(0, 2, 4000, dtype=np.uint64) << np.uint64(63))
    floats += [struct.unpack("<d", struct.pack("<Q", int(b)))[0] for b in bits]
    floats += [float(v) for v in rng.integers(-10 ** 6, 10 ** 6, 2000)]      # 1234.0
    ints = [0, -1, 1, 2 ** 63, -(2 ** 70), 10 ** 40] + [int(v) for v in
                                                     rng.integers(-2 ** 62, 2 ** 62, 1000)]
    return [float(f) for f in floats] + ints + [True, False]


@pytest.mark.parametrize("group,key,every", [
    ("sensor", "noise_stddev", 1), ("speed", "initial", 50), ("", "block_size", 50),
    ("fault", "diameter", 50)])
def test_a_number_s_text_is_what_pyyaml_writes_for_it(empty_caches, group, key, every):
    """The fast path skips PyYAML for bools, ints and floats; on every value here its
    line is the one a plain dump writes (and the dump reads back as the same value):
    all of them under one key, every 50th under three more (the indent and the key are
    the key's own, the value's text is the same under any)."""
    head = cfgmod._HEAD + (f"    {group}:\n" if group else "")
    values = _awkward_numbers()
    assert len(values) > 10000
    for value in values[::every] + [True, False]:
        whole = _dump(group, key, value)
        assert whole == head + cfgmod._entry_yaml(group, key, value), value
        back = yaml.safe_load(whole)["/**"]["ros__parameters"]
        back = back[group][key] if group else back[key]
        assert type(back) is type(value)
        assert back == value or (value != value and back != back)


def test_a_key_that_yaml_would_not_write_plainly_keeps_its_quotes(empty_caches):
    """A key that reads as a bool (``on``) is quoted by PyYAML; the fast path keeps the
    quotes it read off the dump."""
    assert cfgmod._entry_yaml("sensor", "on", 0.25) == "      'on': 0.25\n" == \
        _dump("sensor", "on", 0.25)[len(cfgmod._HEAD + "    sensor:\n"):]


def test_the_group_cache_holds_1025_groups_then_starts_again(empty_caches):
    base = Config().sensor
    groups = [dataclasses.replace(base, noise_stddev=i * 1e-3) for i in range(1026)]
    for g in groups[:1025]:
        cfgmod._group_yaml("sensor", g)
    assert len(cfgmod._GROUP_TEXT) == 1025
    text = cfgmod._group_yaml("sensor", groups[1025])
    assert len(cfgmod._GROUP_TEXT) == 1 and "noise_stddev: 1.025\n" in text


def test_a_recycled_id_does_not_bring_back_another_group_s_text(empty_caches):
    group = Config().sensor
    cfgmod._GROUP_TEXT[id(group)] = (object(), "stale\n")     # another object, same id
    text = cfgmod._group_yaml("sensor", group)
    assert text != "stale\n" and text.startswith("    sensor:\n")
    assert cfgmod._group_yaml("sensor", group) is text        # its own text is kept


def test_an_unexpected_dump_is_named_with_its_first_60_characters(empty_caches, monkeypatch):
    weird = "x" * 59 + "yz" + "w" * 20
    monkeypatch.setattr(cfgmod.yaml, "dump", lambda *a, **k: weird)
    for value in (0.5, "outer"):         # a number's key text, and a string's whole line
        with pytest.raises(ConfigError) as e:
            cfgmod._entry_yaml("sensor", "noise_stddev", value)
        assert str(e.value) == f"sensor.noise_stddev: unexpected YAML {weird[:60]!r}"
        assert cfgmod._KEY_TEXT == {}


def test_a_key_text_that_does_not_end_in_the_probe_is_refused(empty_caches, monkeypatch):
    real = yaml.dump
    monkeypatch.setattr(cfgmod.yaml, "dump",
                        lambda *a, **k: real(*a, **k).replace("'0'", "\"0\""))
    with pytest.raises(ConfigError) as e:
        cfgmod._entry_yaml("sensor", "noise_stddev", 0.5)
    assert str(e.value) == 'sensor.noise_stddev: unexpected YAML \'      noise_stddev: "0"\\n\''

