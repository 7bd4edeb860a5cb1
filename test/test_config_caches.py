"""Config.to_yaml's two caches: bounded, keyed so that nothing stale comes back, and
an unexpected dump named with its start."""

from __future__ import annotations

import dataclasses

import pytest

from bearing_sim_ros import config as cfgmod
from bearing_sim_ros.config import Config, ConfigError


@pytest.fixture
def empty_caches(monkeypatch):
    monkeypatch.setattr(cfgmod, "_ENTRY_TEXT", {})
    monkeypatch.setattr(cfgmod, "_GROUP_TEXT", {})


def test_the_entry_cache_holds_8193_entries_then_starts_again(empty_caches):
    for i in range(8193):
        cfgmod._entry_yaml("sensor", "noise_stddev", i * 1e-3)
    assert len(cfgmod._ENTRY_TEXT) == 8193
    assert cfgmod._entry_yaml("sensor", "noise_stddev", -1.0) == "      noise_stddev: -1.0\n"
    assert len(cfgmod._ENTRY_TEXT) == 1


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
    with pytest.raises(ConfigError) as e:
        cfgmod._entry_yaml("sensor", "noise_stddev", 0.5)
    assert str(e.value) == f"sensor.noise_stddev: unexpected YAML {weird[:60]!r}"

