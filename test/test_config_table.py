"""The documented configuration table is what the code does: every default, every range.

The docs' table (``docs/configuration.md``) is generated from the parameter
dataclasses by ``config.parameter_table``. Each key's documented default must be
the default a Config really has, and each documented bound must be enforced
exactly where the table puts it: a value on an inclusive bound is accepted, one
on an exclusive bound or just past either is refused with a message that names
the key and the value. The table's text is parsed back here, so a bound the
validation forgot, or a formatting that rounds a bound, fails.
"""

import math
import re

import pytest

from bearing_sim_ros.rig.config import Config, _known_keys
from bearing_sim_ros.rig.table import parameter_table, parameter_table_markdown

from conftest import ROOT

HEADER = "| key | default | unit | allowed | meaning |"


def table_rows():
    """(key, documented default, documented allowed text) for every key, read back from
    the Markdown table the docs include."""
    lines = parameter_table_markdown().splitlines()
    assert lines[0] == HEADER
    rows = []
    for line in lines[2:]:
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip())[1:-1]]
        (key,) = re.findall(r"`([^`]+)`", cells[0])
        rows.append((key, cells[1], cells[3]))
    return rows


def test_the_docs_page_includes_the_generated_table():
    page = (ROOT / "docs" / "configuration.md").read_text()
    assert "```{include} _generated/parameters.md" in page
    assert HEADER not in page                    # no hand-written copy that could drift
    assert [r["key"] for r in parameter_table()] == [k for k, _, _ in table_rows()]


ROWS = table_rows()


def number(text):
    """A number as the table writes it: 1e-5, 48000, 3π/2, -2π."""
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
        if allowed in ("any", "true, false") or allowed.startswith("one of "):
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
def test_each_documented_bound_is_enforced_where_the_table_puts_it(key, op, value):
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
                      "background", "installation", "geometry"}
    assert len(BOUNDS) >= 70


def test_the_table_is_the_one_on_record():
    """Every key, default, unit, range and meaning as last documented on purpose.

    The table above is generated from the code, so it follows any change to a bound or a
    default, deliberate or not. This record does not: a change to the documented contract
    (a range a user's config relies on) must be made here too. To accept one, regenerate
    the record with
    ``.venv/bin/python -c "from bearing_sim_ros.rig.table import parameter_table_markdown as t;
    print(t())" > test/parameter_table.md`` and say why in the commit."""
    record = (ROOT / "test" / "parameter_table.md").read_text().rstrip("\n").splitlines()
    current = parameter_table_markdown().splitlines()
    changed = [f"- {a}\n+ {b}" for a, b in zip(record, current) if a != b]
    assert len(record) == len(current) and not changed, "\n".join(changed[:10])
