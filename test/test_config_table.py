"""The README's configuration table is what the code does: every default, every range.

Each key's documented default must be the default a Config really has, and
each documented bound must be enforced exactly where the README puts it: a
value on an inclusive bound is accepted, one on an exclusive bound or just
past either is refused with a message that names the key and the value.
"""

import math
import re

import pytest

from bearing_sim_ros.config import Config, _known_keys

from conftest import ROOT

HEADER = "| key | default | unit | allowed | meaning |"


def table_rows():
    """(key, documented default or None, documented allowed text) for every README key."""
    lines = (ROOT / "README.md").read_text().splitlines()
    rows = []
    for line in lines[lines.index(HEADER) + 2:]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        names = re.findall(r"`([^`]+)`", cells[0])
        group = names[0].split(".")[0] + "." if "." in names[0] else ""
        keys = [n if "." in n or not group else group + n for n in names]
        defaults = [d.strip() for d in cells[1].split(",")] if cells[1] else [None]
        if len(defaults) != len(keys):
            defaults = [cells[1] or None] * len(keys)
        allowed = [a.strip() for a in cells[3].split(";")]
        if len(allowed) != len(keys):
            allowed = allowed * len(keys)
        rows += zip(keys, defaults, allowed)
    return rows


ROWS = table_rows()


def number(text):
    """A README number: 1e-5, 48000, 3π/2, -2π."""
    m = re.fullmatch(r"(-?\d*)π(?:/(\d+))?", text)
    if m:
        factor = {"": 1, "-": -1}.get(m[1], None)
        factor = float(m[1]) if factor is None else factor
        return factor * math.pi / (int(m[2]) if m[2] else 1)
    return int(text) if re.fullmatch(r"-?\d+", text) else float(text)


def test_the_table_names_every_key_once():
    keys = [k for k, _, _ in ROWS]
    assert len(keys) == len(set(keys))
    assert set(keys) == set(_known_keys())


@pytest.mark.parametrize("key,text", [(k, d) for k, d, _ in ROWS if d is not None])
def test_documented_defaults_are_the_defaults(key, text):
    actual = Config().flat()[key]
    if text in ("[]", '""'):
        assert actual in ((), "", [])
    elif text in ("true", "false"):
        assert actual is (text == "true")
    elif re.fullmatch(r"[a-z]+", text):
        assert actual == text
    else:
        assert actual == pytest.approx(number(text), rel=1e-12)


def bounds():
    for key, _, allowed in ROWS:
        if allowed in ("any", "listed", "true, false"):
            continue
        kind = _known_keys()[key]["kind"]
        for part in allowed.split(","):
            op, value = part.split()
            yield key, op, kind(number(value))


BOUNDS = list(bounds())


def refusal(key, value):
    """The range error for key = value, or None if the range check lets it through.

    A value may still break a relation between keys (too many balls for the pitch
    circle, say); that error does not state a range of the key and is not a refusal.
    """
    try:
        Config().with_overrides({key: value})
    except ValueError as exc:
        text = str(exc)
        if re.search(re.escape(f"{key} = {value!r}: ") + r"(expected \w+, )?must be [<>]", text):
            return text
    return None


def nudge(value, direction):
    if isinstance(value, int):
        return value + direction
    step = max(abs(value) * 1e-9, 1e-15)
    return value + direction * step


@pytest.mark.parametrize("key,op,value", BOUNDS, ids=[f"{k}{o}{v:g}" for k, o, v in BOUNDS])
def test_each_documented_bound_is_enforced_where_the_readme_puts_it(key, op, value):
    inside = {">": 1, ">=": 1, "<": -1, "<=": -1}[op]
    if op in (">=", "<="):
        assert refusal(key, value) is None, (key, value)
    else:
        assert refusal(key, value) is not None, (key, value)
    assert refusal(key, nudge(value, inside)) is None, (key, nudge(value, inside))
    message = refusal(key, nudge(value, -inside))
    assert message is not None, (key, nudge(value, -inside))
    assert "must be" in message


def test_the_table_checks_something_in_every_numeric_group():
    groups = {k.split(".")[0] for k, _, _ in BOUNDS if "." in k}
    assert groups == {"rotor", "bearing", "fault", "speed", "sampling", "sensor", "path",
                      "background", "installation"}
    assert len(BOUNDS) >= 70
