"""The shipped Foxglove layout reads real topics and fields of a rig bag."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from bearing_sim_ros import cli
from bearing_sim_ros.physics.geometry import FRAMES, RIG_FRAME
from bearing_sim_ros.io import messages

from conftest import PAPER

LAYOUT = Path(__file__).resolve().parents[1] / "docs" / "foxglove_layout.json"


def _panels(node):
    if isinstance(node, str):
        yield node
    else:
        yield from _panels(node["first"])
        yield from _panels(node["second"])


def _resolve(msg, path: str):
    """Follow a Foxglove message path (``a.b[0].c``) into a decoded message."""
    for name, index in re.findall(r"\.?([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?", path):
        msg = getattr(msg, name)
        if index:
            msg = msg[int(index)]
    return msg


@pytest.fixture(scope="module")
def decoded(tmp_path_factory):
    """topic -> decoded messages of a 1 s bag with markers, via Foxglove's mcap readers."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    bag = tmp_path_factory.mktemp("fox") / "bag"
    assert cli.main(["simulate", "--config", str(PAPER), "-d", "1", "-q", "--record",
                     str(bag), "--set", "markers=true"]) == 0
    out = {}
    with open(bag / "bag_0.mcap", "rb") as f:
        for _, channel, _, msg in make_reader(
                f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            out.setdefault(channel.topic, []).append(msg)
    return out


def test_every_panel_of_the_layout_is_placed_and_configured():
    layout = json.loads(LAYOUT.read_text())
    placed = list(_panels(layout["layout"]))
    assert sorted(placed) == sorted(layout["configById"])
    kinds = {p.split("!")[0] for p in placed}
    assert kinds >= {"3D", "Plot", "DiagnosticSummary"}


def test_every_topic_and_field_the_layout_reads_is_in_a_rig_bag(decoded):
    layout = json.loads(LAYOUT.read_text())
    paths = []
    for panel, cfg in layout["configById"].items():
        paths += [p["value"] for p in cfg.get("paths", [])]
        paths += [cfg[k] for k in ("topicToRender", "topicPath") if k in cfg]
        paths += list(cfg.get("topics", {}))
    assert len(paths) >= 8
    numeric = {p["value"] for cfg in layout["configById"].values()
               for p in cfg.get("paths", [])}
    for path in paths:
        if path == "/diagnostics":       # the live node's, not in an offline bag
            assert messages.GLOBAL_TOPICS[path] == messages.DIAGNOSTIC_ARRAY
            continue
        topic = max((t for t in decoded if path == t or path.startswith(t + ".")), key=len,
                    default=None)
        assert topic is not None, f"{path}: no such topic in a rig bag"
        field = path[len(topic):]
        for msg in decoded[topic]:
            value = _resolve(msg, field)
            if path in numeric:          # a plot needs a number
                assert isinstance(value, (int, float)), path
    frames = {k.split(":", 1)[1] for cfg in layout["configById"].values()
              for k in cfg.get("transforms", {})}
    tf = decoded["/tf_static"][0].transforms
    assert frames == {RIG_FRAME, *FRAMES} == {tf[0].header.frame_id,
                                              *(t.child_frame_id for t in tf)}
    assert layout["configById"]["3D!rig"]["followTf"] == RIG_FRAME
