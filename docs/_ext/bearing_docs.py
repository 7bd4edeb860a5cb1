"""Sphinx extension: pages generated from the code, so they cannot drift from it.

At ``builder-inited`` it writes ``docs/_generated/parameters.md``: the table of
every config key (default, unit, allowed range, meaning), made by
:func:`bearing_sim_ros.rig.table.parameter_table` from the parameter dataclasses,
the same source as the ROS parameter descriptors and the validation.
"""

from pathlib import Path


def _write_tables(app) -> None:
    from bearing_sim_ros.rig.table import parameter_table_markdown

    out = Path(app.srcdir) / "_generated"
    out.mkdir(exist_ok=True)
    text = parameter_table_markdown() + "\n"
    target = out / "parameters.md"
    if not target.exists() or target.read_text() != text:   # unchanged: no rebuild
        target.write_text(text)


def setup(app):
    app.connect("builder-inited", _write_tables)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
