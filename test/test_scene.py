"""Frames on /tf_static and the 3D markers: placed by the geometry, drawn from the state."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
import yaml

from bearing_sim_ros import cli
from bearing_sim_ros.physics.geometry import FRAMES, MODEL_AXES
from bearing_sim_ros.io import scene
from bearing_sim_ros.rig.frontend import Rig

from bag_helpers import mcap_messages, rosbags_messages
from conftest import PAPER, paper_config


def rotate(q, v):
    """v turned by the unit quaternion q = (x, y, z, w) (Hamilton product q v q*)."""
    x, y, z, w = q
    u = np.array([x, y, z])
    v = np.asarray(v, dtype=float)
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def test_bearing_frames_carry_the_model_axes_into_rep103():
    # Model x is horizontal across the shaft, y is up (the Imu's +g), z along the shaft.
    assert np.allclose(rotate(MODEL_AXES, [1, 0, 0]), [0, 1, 0])     # -> rig y (left)
    assert np.allclose(rotate(MODEL_AXES, [0, 1, 0]), [0, 0, 1])     # -> rig z (up)
    assert np.allclose(rotate(MODEL_AXES, [0, 0, 1]), [1, 0, 0])     # -> rig x (the shaft)
    assert math.isclose(sum(c * c for c in MODEL_AXES), 1.0)
    # Gravity in a bearing frame (-y) points down in the rig.
    assert np.allclose(rotate(MODEL_AXES, [0, -9.81, 0]), [0, 0, -9.81])


def test_tf_static_places_each_frame_where_the_geometry_puts_it():
    cfg = paper_config(geometry__bearing_span=0.62, geometry__disk_position=0.7,
                       geometry__shaft_height=0.21)
    msg = scene.tf_static(cfg, 2.5)
    assert msg.topic == "/tf_static" and msg.time == 2.5
    got = {t["child_frame_id"]: t for t in msg.fields["transforms"]}
    assert list(got) == list(FRAMES)
    want = {"left_bearing": (0.0, 0.0, 0.21), "right_bearing": (0.62, 0.0, 0.21),
            "disk": (0.7, 0.0, 0.21)}
    for name, t in got.items():
        assert t["header"]["frame_id"] == "rig"
        tr = t["transform"]["translation"]
        assert (tr["x"], tr["y"], tr["z"]) == want[name]
        # The journal's 1 mm up in its own frame is 1 mm up in the rig.
        q = tuple(t["transform"]["rotation"][k] for k in "xyzw")
        assert np.allclose(np.array(want[name]) + rotate(q, [0, 1e-3, 0]),
                           np.array(want[name]) + [0, 0, 1e-3])


def test_a_shaft_thicker_than_the_inner_race_is_refused_by_name():
    with pytest.raises(ValueError, match=r"geometry.shaft_diameter = 0.05: must be < "
                                         r"bearing.pitch_diameter - bearing.ball_diameter"):
        paper_config(geometry__shaft_diameter=0.05)
    b = paper_config().bearing
    bore = b.pitch_diameter - b.ball_diameter
    with pytest.raises(ValueError, match="geometry.shaft_diameter"):
        paper_config(geometry__shaft_diameter=bore)               # touching is not fitting
    assert paper_config(geometry__shaft_diameter=bore * (1 - 1e-9)).geometry.shaft_diameter


def _marker_runs(seconds, speed_to=None, **overrides):
    """(block, truth, marker dicts by ns) for every block that carried markers."""
    cfg = paper_config(markers=True, **overrides)
    rig = Rig(cfg)
    if speed_to is not None:
        rig.set_speed(speed_to)
    out = []
    while rig.session.time < seconds - 1e-9:
        block, msgs = rig.step()
        arrays = [m for m in msgs if m.topic == "markers"]
        assert len(arrays) <= 1
        if arrays:
            by_ns = {}
            for mk in arrays[0].fields["markers"]:
                by_ns.setdefault(mk["ns"], []).append(mk)
            out.append((block, rig.session.ground_truth(), arrays[0], by_ns))
    return cfg, out


def test_markers_come_five_times_a_simulated_second_whatever_the_block_size():
    for block_rate in (50.0, 40.0, 80.0):
        cfg, runs = _marker_runs(2.0, sampling__block_rate=block_rate)
        period = cfg.sampling.rate / scene.MARKER_RATE
        starts = [b.start for b, *_ in runs]
        # Each marker block holds the sample k x fs/5, for k = 0, 1, ... 9: 10 in 2 s.
        assert len(runs) == 10, block_rate
        for k, (b, *_rest) in enumerate(runs):
            assert b.start <= k * period < b.start + b.n, (block_rate, k, starts)


def test_balls_sit_at_the_cage_angle_and_defects_where_the_kinematics_put_them():
    # Over a speed ramp with cage slip, every ball of every marker array against the
    # cage angle of the block's last sample.
    cfg, runs = _marker_runs(3.0, speed_to=260.0, speed__initial=150.0,
                             bearing__slip_stddev=0.02,
                             fault__type="inner", fault__start_angle=0.4,
                             fault__additional=("outer left 6e-4 angle=4.0",
                                                "ball right 6e-4 ball=3"))
    b = cfg.bearing
    r_in = 0.5 * (b.pitch_diameter - b.ball_diameter)
    r_out = 0.5 * (b.pitch_diameter + b.ball_diameter)
    worst = 0.0
    assert len(runs) == 15
    for block, truth, array, by_ns in runs:
        phic = block.channels["cage/angle"][-1]
        phi = block.channels["shaft/angle"][-1]
        assert array.fields["markers"][0]["action"] == scene.DELETEALL
        for bearing in ("left", "right"):
            (balls,) = by_ns[f"{bearing}/balls"]
            assert balls["header"]["frame_id"] == f"{bearing}_bearing"
            pts = balls["points"]
            assert len(pts) == b.ball_count
            assert np.allclose(np.hypot(pts[:, 0], pts[:, 1]), 0.5 * b.pitch_diameter)
            want = phic + 2 * np.pi * np.arange(b.ball_count) / b.ball_count
            err = np.angle(np.exp(1j * (np.arctan2(pts[:, 1], pts[:, 0]) - want)))
            worst = max(worst, float(np.max(np.abs(err))))
            red = [k for k, c in enumerate(balls["colors"]) if c["g"] < 0.2]
            assert red == ([3] if bearing == "right" else [])
        assert sorted(mk["id"] for mk in by_ns["defect"]) == [0, 1, 2]
        inner_ring = by_ns["right/inner_ring"][0]["points"]
        centre = inner_ring[:-1, :2].mean(axis=0)     # the journal's drawn position
        for mk in by_ns["defect"]:
            pos = np.array([mk["pose"]["position"][k] for k in "xyz"])
            if mk["id"] == 0:          # inner, right: turns with the shaft
                rel = pos[:2] - centre
                assert math.isclose(np.hypot(*rel), r_in, rel_tol=1e-9)
                assert abs(np.angle(np.exp(1j * (np.arctan2(rel[1], rel[0])
                                                 - (phi + 0.4))))) < 1e-9
            elif mk["id"] == 1:        # outer, left: fixed at its angle
                assert mk["header"]["frame_id"] == "left_bearing"
                assert np.allclose(pos[:2], r_out * np.array([math.cos(4.0), math.sin(4.0)]))
            else:                      # ball 3, right: on that ball
                assert mk["header"]["frame_id"] == "right_bearing"
                (balls,) = by_ns["right/balls"]
                assert np.allclose(pos, balls["points"][3])
    assert worst < 1e-6
    speeds = [block.channels["shaft/speed"][-1] for block, *_ in runs]
    assert speeds[0] < 160 and speeds[-1] > 250          # the ramp was on


def test_orbits_are_the_journal_path_about_its_mean_magnified():
    cfg, runs = _marker_runs(1.0, geometry__orbit_scale=2500.0)
    rig_blocks = []
    rig = Rig(paper_config())
    while rig.session.time < 1.0 - 1e-9:
        rig_blocks.append(rig.session.advance())
    disp = np.concatenate([b.channels["right/displacement"] for b in rig_blocks])
    stride = int(round(cfg.sampling.rate / scene.ORBIT_POINT_RATE))
    keep = int(round(scene.ORBIT_SECONDS * cfg.sampling.rate / stride))
    for block, truth, array, by_ns in runs[2:]:
        end = block.start + block.n
        kept = disp[:end:stride][-keep:]                 # every stride-th sample, globally
        (orbit,) = by_ns["right/orbit"]
        want = (kept - kept.mean(axis=0)) * 2500.0
        assert np.allclose(orbit["points"][:, :2], want, rtol=0, atol=1e-12)
        assert np.all(orbit["points"][:, 2] == 0)
        ring = by_ns["right/inner_ring"][0]["points"]
        jx, jy = want[-1] if (end - 1) % stride == 0 else (
            (disp[end - 1] - kept.mean(axis=0)) * 2500.0)
        assert np.allclose(ring[:-1, :2].mean(axis=0), (jx, jy), atol=1e-12)


def test_turning_markers_off_at_runtime_clears_them_once():
    cfg = paper_config(markers=True)
    rig = Rig(cfg)
    rig.step()
    rig.apply(rig.candidate({"markers": False}))
    _, msgs = rig.step()
    (clear,) = [m for m in msgs if m.topic == "markers"]
    assert [mk["action"] for mk in clear.fields["markers"]] == [scene.DELETEALL]
    for _ in range(20):
        _, msgs = rig.step()
        assert not [m for m in msgs if m.topic == "markers"]
    assert rig.events[-1]["kind"] == "config"      # recorded: a regenerated bag has it too


def test_every_recording_file_starts_with_the_frames_and_foxglove_decodes_every_topic(tmp_path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    bag = tmp_path / "bag"
    assert cli.main(["simulate", "--config", str(PAPER), "-d", "1.2", "-q", "--record",
                     str(bag), "--set", "geometry.bearing_span=0.55", "markers=true",
                     "record_max_duration=0.5", "publish_clock=true"]) == 0
    files = sorted(bag.glob("*.mcap"))
    assert len(files) >= 2
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in info["topics_with_message_count"]}
    assert counts["/tf_static"] == len(files) and counts["/bearing_sim/markers"] == 6
    for path in files:
        with open(path, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            decoded = list(reader.iter_decoded_messages(log_time_order=True))
        first_schema, first_channel, first_msg, first = decoded[0]
        assert first_channel.topic == "/tf_static"
        assert "transient_local" in first_channel.metadata["offered_qos_profiles"]
        assert first_msg.log_time == min(m.log_time for _, _, m, _ in decoded)
        frames = {t.child_frame_id: t.transform.translation for t in first.transforms}
        assert frames["right_bearing"].x == 0.55
        # Foxglove's own readers decode every topic of the file.
        assert {c.topic for _, c, _, _ in decoded} >= {
            "/tf_static", "/bearing_sim/markers", "/bearing_sim/right/accel", "/clock",
            "/bearing_sim/ground_truth", "/bearing_sim/right/imu"}
    # rosbags, which knows tf2_msgs, reads the frames with the configured geometry.
    tf = [msg for topic, kind, _, msg in rosbags_messages(bag) if topic == "/tf_static"]
    assert len(tf) == len(files)
    assert [t.child_frame_id for t in tf[0].transforms] == list(FRAMES)
    assert tf[0].transforms[1].transform.translation.x == 0.55
    assert tf[0].transforms[2].transform.translation.x == 0.2
    assert len(mcap_messages(bag)) == info["message_count"]


@pytest.mark.ros
def test_the_node_publishes_markers_at_their_rate_with_the_balls_at_the_cage_angle():
    from visualization_msgs.msg import MarkerArray

    from rig_harness import DEEP, in_process_rig

    class CageAngles:
        """A sink: the cage angle at the last sample of every block, by block end time."""

        def __init__(self):
            self.at = {}

        def write(self, block, out):
            end = block.start + block.n
            self.at[end] = float(block.channels["cage/angle"][-1])

        def close(self):
            pass

    with in_process_rig(real_time_factor=0.0, markers=True, speed__initial=200.0) as (
            rig, probe, rec, spin):
        got = []
        probe.create_subscription(MarkerArray, "/bearing_sim/markers", got.append, DEEP)
        cage = CageAngles()
        rig.sinks.append(cage)
        spin(lambda: len(got) >= 12 and rig.session.time >= 2.4)
        rig._stop_pacing()
        fs = rig.config.sampling.rate
        n_balls = rig.config.bearing.ball_count
        # 5 a simulated second: one per 9600 samples, the first with block 0.
        period = int(fs / scene.MARKER_RATE)
        expected = (max(cage.at) - 1) // period + 1
        spin(lambda: len(got) >= expected)
        assert len(got) == expected
    worst = 0.0
    for array in got:
        stamp = array.markers[1].header.stamp
        end = round((stamp.sec + stamp.nanosec * 1e-9) * fs)
        assert end in cage.at
        (balls,) = [mk for mk in array.markers if mk.ns == "right/balls"]
        pts = np.array([(p.x, p.y) for p in balls.points])
        want = cage.at[end] + 2 * np.pi * np.arange(n_balls) / n_balls
        err = np.angle(np.exp(1j * (np.arctan2(pts[:, 1], pts[:, 0]) - want)))
        worst = max(worst, float(np.abs(err).max()))
    assert worst < 1e-6


def test_the_geometry_keys_are_what_the_docs_table_says():
    """docs/ros-integration.md lists the geometry keys by hand: defaults and ranges."""
    import dataclasses

    from bearing_sim_ros.rig.config import Config
    from conftest import ROOT

    text = (ROOT / "docs" / "ros-integration.md").read_text()
    rows = re.findall(r"^\| `geometry\.(\w+)` \| ([-0-9.e]+) \| ([^|]+) \|", text, flags=re.M)
    g = Config().geometry
    assert {name for name, _, _ in rows} == {f.name for f in dataclasses.fields(g)}
    with pytest.raises(dataclasses.FrozenInstanceError):
        g.bearing_span = 1.0
    for name, default, allowed in rows:
        key = f"geometry__{name}"
        assert getattr(g, name) == float(default), name
        for bound in (b.strip() for b in allowed.split(",")):
            op, value = bound.split(" ", 1)
            if value == "D − d":
                continue                                  # the relation, tested above
            v = float(value)
            step = max(abs(v), 1.0) * 1e-9
            if op == ">":
                with pytest.raises(ValueError, match=f"geometry.{name}"):
                    paper_config(**{key: v})
                assert getattr(paper_config(**{key: v + step}).geometry, name) == v + step
            elif op == ">=":
                assert getattr(paper_config(**{key: v}).geometry, name) == v
                with pytest.raises(ValueError, match=f"geometry.{name}"):
                    paper_config(**{key: v - step})
            elif op == "<=":
                assert getattr(paper_config(**{key: v}).geometry, name) == v
                with pytest.raises(ValueError, match=f"geometry.{name}"):
                    paper_config(**{key: v + step})
            else:
                raise AssertionError(f"{name}: unknown bound {bound!r}")


def test_the_drawn_sizes_follow_the_geometry():
    """Shaft, disk, mark, rings, orbit lines and defect sizes, from the geometry keys and
    the drawing sizes scene.py names."""
    cfg, runs = _marker_runs(0.25, geometry__disk_position=0.7, geometry__disk_width=0.05,
                             fault__type="outer", fault__diameter=4e-3,
                             fault__additional=("inner left 2e-4", "ball right 6e-4 ball=1"))
    g, b = cfg.geometry, cfg.bearing
    block, truth, array, by_ns = runs[-1]
    (shaft,) = by_ns["shaft"]
    reach = scene.SHAFT_REACH * b.pitch_diameter
    lo, hi = -reach, 0.7 + 0.025 + reach          # the overhung disk is the outermost part
    assert shaft["pose"]["position"]["z"] == pytest.approx(0.5 * (lo + hi))
    assert shaft["scale"] == {"x": g.shaft_diameter, "y": g.shaft_diameter,
                              "z": pytest.approx(hi - lo)}
    (disk,) = by_ns["disk"]
    assert disk["scale"] == {"x": g.disk_diameter, "y": g.disk_diameter, "z": 0.05}
    d = block.channels["disk/displacement"][-1] * g.orbit_scale
    assert (disk["pose"]["position"]["x"], disk["pose"]["position"]["y"]) == (d[0], d[1])
    (mark,) = by_ns["shaft_mark"]
    start, end = mark["points"]
    assert start[2] == end[2] == 0.025 + scene.MARK_GAP
    assert np.hypot(*(end - start)[:2]) == pytest.approx(scene.MARK_LENGTH * g.disk_diameter)
    phi = block.channels["shaft/angle"][-1]
    assert math.atan2(*(end - start)[1::-1]) == pytest.approx(math.atan2(math.sin(phi),
                                                                         math.cos(phi)))
    assert (mark["scale"]["x"], mark["scale"]["y"]) == (scene.MARK_SHAFT, scene.MARK_HEAD)
    for bearing in ("left", "right"):
        for ring in ("outer_ring", "inner_ring"):
            (m,) = by_ns[f"{bearing}/{ring}"]
            assert m["scale"]["x"] == scene.RING_LINE and len(m["points"]) == \
                scene.CIRCLE_POINTS + 1
            assert np.allclose(m["points"][0], m["points"][-1])          # a closed circle
        (orbit,) = by_ns[f"{bearing}/orbit"]
        assert orbit["scale"]["x"] == scene.ORBIT_LINE
        stride = cfg.sampling.rate / scene.ORBIT_POINT_RATE
        assert len(orbit["points"]) == round(scene.ORBIT_SECONDS * cfg.sampling.rate / stride)
    sizes = {mk["id"]: mk["scale"]["x"] for mk in by_ns["defect"]}
    assert sizes[0] == 4e-3                                   # larger than the least size
    assert sizes[1] == scene.DEFECT_MIN * b.ball_diameter     # 0.2 mm: drawn at the least
    assert sizes[2] == scene.BALL_DEFECT * b.ball_diameter    # around its ball
    assert all(c == pytest.approx(1.0) for mk in array.fields["markers"][1:]
               for c in [mk["color"]["a"]])


def test_marker_types_and_actions_are_visualization_msgs_own():
    from visualization_msgs.msg import Marker

    assert (scene.ARROW, scene.CYLINDER, scene.SPHERE, scene.LINE_STRIP,
            scene.SPHERE_LIST) == (Marker.ARROW, Marker.CYLINDER, Marker.SPHERE,
                                   Marker.LINE_STRIP, Marker.SPHERE_LIST)
    assert (scene.ADD, scene.DELETEALL) == (Marker.ADD, Marker.DELETEALL)


def test_colours_read_as_written():
    assert scene._hex("#e61a1a") == (230 / 255, 26 / 255, 26 / 255, 1.0)
    assert scene._hex("#00ff80") == (0.0, 1.0, 128 / 255, 1.0)


def test_every_marker_is_plain_and_lasts_until_replaced():
    """Poses unrotated in their frames, points in the frame's z = 0 plane, forever, not
    frame-locked, no texture or mesh: what RViz and Foxglove need to draw them as meant."""
    cfg, runs = _marker_runs(0.25, geometry__disk_position=-0.1, fault__type="outer",
                             fault__additional=("inner left 2e-4", "ball right 6e-4 ball=1"))
    g, b = cfg.geometry, cfg.bearing
    block, truth, array, by_ns = runs[-1]
    clear, *markers = array.fields["markers"]
    assert clear["action"] == scene.DELETEALL and clear["ns"] == ""
    assert clear["points"].shape == (0, 3)
    for mk in markers:
        assert mk["action"] == scene.ADD
        assert mk["pose"]["orientation"] == {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}, mk["ns"]
        assert mk["lifetime"] == {"sec": 0, "nanosec": 0} and mk["frame_locked"] is False
        assert mk["texture"] == {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
                                 "format": "", "data": b""}
        assert mk["mesh_file"] == {"filename": "", "data": b""}
        assert mk["mesh_use_embedded_materials"] is False and mk["uv_coordinates"] == []
        assert mk["id"] == (mk["id"] if mk["ns"] == "defect" else 0)
        if mk["type"] in (scene.LINE_STRIP, scene.SPHERE_LIST):
            assert mk["pose"]["position"] == {"x": 0.0, "y": 0.0, "z": 0.0}, mk["ns"]
            assert np.all(mk["points"][:, 2] == 0.0), mk["ns"]
            assert (mk["scale"]["y"], mk["scale"]["z"]) == ((0.0, 0.0) if mk["type"] ==
                                                            scene.LINE_STRIP else
                                                            (b.ball_diameter,) * 2)
        elif mk["type"] == scene.SPHERE:
            assert mk["pose"]["position"]["z"] == 0.0
            assert mk["points"].shape == (0, 3)
        elif mk["type"] == scene.CYLINDER:
            assert mk["points"].shape == (0, 3)         # a shape, placed by its pose only
        else:
            assert mk["points"].shape == (2, 3)         # the arrow: from and to
    (shaft,) = by_ns["shaft"]
    assert (shaft["pose"]["position"]["x"], shaft["pose"]["position"]["y"]) == (0.0, 0.0)
    # The disk overhangs the left bearing: the shaft reaches past it.
    reach = scene.SHAFT_REACH * b.pitch_diameter
    lo, hi = -0.1 - 0.5 * g.disk_width - reach, g.bearing_span + reach
    assert shaft["pose"]["position"]["z"] == pytest.approx(0.5 * (lo + hi))
    assert shaft["scale"]["z"] == pytest.approx(hi - lo)
    (disk,) = by_ns["disk"]
    assert disk["pose"]["position"]["z"] == 0.0
    (mark,) = by_ns["shaft_mark"]
    assert mark["scale"]["z"] == 0.0                  # the viewer's default head length
    # The circles start at angle 0 and turn counter-clockwise, like the angles.
    (ring,) = by_ns["right/outer_ring"]
    angles = np.unwrap(np.arctan2(ring["points"][:, 1], ring["points"][:, 0]))
    assert np.allclose(angles, np.linspace(0, 2 * np.pi, scene.CIRCLE_POINTS + 1))
    assert np.allclose(np.hypot(ring["points"][:, 0], ring["points"][:, 1]),
                       0.5 * (b.pitch_diameter + b.ball_diameter))
    assert scene.tf_static(cfg).fields["transforms"][0]["header"]["stamp"] == {"sec": 0,
                                                                               "nanosec": 0}


def test_the_drawing_sizes_are_the_documented_ones():
    """docs/ros-integration.md states the drawing sizes; scene.py must use those."""
    from conftest import ROOT

    text = (ROOT / "docs" / "ros-integration.md").read_text()
    stated = dict(re.findall(r"^\| `(\w+)` \| ([-0-9.e]+) \|", text, flags=re.M))
    names = ("RING_LINE", "ORBIT_LINE", "SHAFT_REACH", "MARK_LENGTH", "MARK_GAP", "MARK_SHAFT",
             "MARK_HEAD", "DEFECT_MIN", "BALL_DEFECT", "CIRCLE_POINTS", "ORBIT_SECONDS",
             "ORBIT_POINT_RATE", "MARKER_RATE")
    for name in names:
        assert float(stated[name]) == getattr(scene, name), name


def test_markers_off_by_default_and_on_again_start_a_fresh_orbit():
    cfg = paper_config(sampling__block_rate=48.0)       # 1000-sample blocks: not 24-aligned
    stream = scene.MarkerStream(cfg)
    assert not stream.enabled
    rig = Rig(cfg)
    blocks = [rig.session.advance() for _ in range(12)]
    truth = rig.session.ground_truth()
    assert all(stream.messages(b, truth) == [] for b in blocks[:3])
    stream.set_enabled(True)
    stream.set_enabled(True)                            # on twice: nothing to clear
    got = [stream.messages(b, truth) for b in blocks[3:10]]
    assert all(m == [] or m[0].fields["markers"][0]["action"] == scene.DELETEALL and
               len(m[0].fields["markers"]) > 1 for m in got)
    # Every stride-th sample by global index, whatever the block edges.
    disp = np.concatenate([b.channels["right/displacement"] for b in blocks[3:10]])
    stride = round(cfg.sampling.rate / scene.ORBIT_POINT_RATE)
    start = blocks[3].start
    want = disp[(-start) % stride::stride]
    assert np.array_equal(np.asarray(stream._paths["right"]), want)
    stream.set_enabled(False)
    (clear,) = stream.messages(blocks[10], truth)
    assert [m["action"] for m in clear.fields["markers"]] == [scene.DELETEALL]
    stream.set_enabled(True)
    stream.messages(blocks[11], truth)
    assert len(stream._paths["right"]) == len(range((-blocks[11].start) % stride, 1000, stride))


def test_a_block_carries_markers_when_it_holds_the_sample_even_as_its_last():
    stream = scene.MarkerStream(paper_config(markers=True))
    period = 9600
    assert stream.due(period - 959, 960)          # the multiple is the block's last sample
    assert not stream.due(period - 960, 960)      # it ends just before it
    assert stream.due(period, 960) and stream.due(0, 1)
    assert not stream.due(period + 1, 960 * 9)
