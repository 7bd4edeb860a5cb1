"""The config keys as the docs list them, made from the parameter dataclasses.

The same fields drive the validation and the ROS parameter descriptors, so the
table in ``docs/configuration.md`` cannot drift from what the rig accepts.
"""

from __future__ import annotations

from .config import KNOWN_KEYS, Config, _number_text

__all__ = ["parameter_table", "parameter_table_markdown"]


def _default_text(value) -> str:
    if isinstance(value, str):
        return value if value else '""'
    if isinstance(value, (list, tuple)):
        return "[]" if not value else ", ".join(map(str, value))
    return _number_text(value)


def _allowed_text(meta: dict) -> str:
    if meta["choices"]:
        return "one of " + ", ".join(f"`{c}`" for c in meta["choices"])
    if meta["kind"] is bool:
        return "true, false"
    parts = [f"{op} {_number_text(meta[key])}" for key, op in
             (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")) if meta[key] is not None]
    return ", ".join(parts) if parts else "any"


def parameter_table() -> list[dict[str, str]]:
    """Every config key as the docs list it: ``key``, ``default``, ``unit``, ``allowed``
    and ``meaning``, made from the parameter dataclasses (the source the validation and
    the ROS parameter descriptors use too), in the order the groups are written out."""
    defaults = Config().flat()
    return [{"key": key, "default": _default_text(defaults[key]), "unit": meta["unit"],
             "allowed": _allowed_text(meta), "meaning": meta["doc"]}
            for key, meta in KNOWN_KEYS.items()]


def parameter_table_markdown() -> str:
    """:func:`parameter_table` as a Markdown table (the docs' configuration page)."""
    def cell(text: str) -> str:
        return text.replace("|", "\\|")

    lines = ["| key | default | unit | allowed | meaning |", "|---|---|---|---|---|"]
    for row in parameter_table():
        lines.append(f"| `{row['key']}` | {cell(row['default'])} | {cell(row['unit'])} | "
                     f"{row['allowed']} | {cell(row['meaning'])} |")
    return "\n".join(lines)
