"""Recording: rosbag2 layout, independent readers, CDR bytes, rotation, regeneration."""

import array
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from bearing_sim_ros import cli
from bearing_sim_ros.io import cdr, messages as m
from bearing_sim_ros.io.bag import open_bag
from bearing_sim_ros.io.ros_types import SCHEMAS, TYPE_HASHES
from bearing_sim_ros.rig.session import Session, concatenate

from bag_helpers import block_arrays, mcap_messages, rosbags_messages
from conftest import PAPER, paper_config
from timing import bound

RIG_TOPICS = {f"/bearing_sim/{t}": ty for t, ty in m.TOPICS.items()}


def record(tmp_path, duration="1", *sets, name="bag"):
    out = tmp_path / name
    args = ["simulate", "--config", str(PAPER), "-d", duration, "-q", "--record", str(out)]
    if sets:
        args += ["--set", *sets]
    assert cli.main(args) == 0
    return out


def sample_stream(**overrides):
    cfg = paper_config(**overrides)
    session, stream = Session(cfg), m.MessageStream(cfg, "/bearing_sim")
    out = []
    for _ in range(3):
        block = session.advance()
        out += stream.block_messages(block, session.ground_truth())
    out.append(m.diagnostics("/bearing_sim", 1.0, [(1, "rig", "text", {"x": 1.5})]))
    out.append(m.OutMessage("shaft/joint_state", m.JOINT_STATE, 0.0, {
        "header": {"stamp": {"sec": 3, "nanosec": 9}, "frame_id": "ab"}, "name": ["a", "bcd"],
        "position": [], "velocity": [1.5], "effort": [2.0, 3.0]}))
    return out


def test_cdr_bytes_equal_mcap_ros2_and_round_trip_through_rclpy():
    from mcap_ros2._dynamic import serialize_dynamic
    from rclpy.serialization import deserialize_message

    from bearing_sim_ros.ros.convert import MSG_CLASSES, to_msg

    from rosbags.typesys import Stores, get_typestore

    from bearing_sim_ros.io.scene import tf_static

    encoders = {t: serialize_dynamic(t, SCHEMAS[t])[t] for t in SCHEMAS}
    msgs = sample_stream(publish_clock=True, sensor__noise_stddev=0.3, markers=True,
                         fault__type="ball")
    msgs.append(tf_static(paper_config(geometry__bearing_span=0.55), 1.25))
    # Every Marker field the rig leaves empty, filled once, so the encoder is pinned there too.
    full = msgs[[x.type for x in msgs].index(m.MARKER_ARRAY)]
    extra = dict(full.fields["markers"][1], text="shaft", mesh_resource="package://x/y.stl",
                 uv_coordinates=[{"u": 0.25, "v": 0.5}, {"u": 1.0, "v": 0.0}],
                 texture={"header": {"stamp": {"sec": 7, "nanosec": 3}, "frame_id": "cam"},
                          "format": "png", "data": b"\x01\x02\x03"},
                 mesh_file={"filename": "y.stl", "data": b"\x04\x05"}, frame_locked=True,
                 mesh_use_embedded_materials=True, lifetime={"sec": 2, "nanosec": 9})
    msgs.append(m.OutMessage("markers", m.MARKER_ARRAY, 0.5,
                             {"markers": [extra, full.fields["markers"][2]]}))
    assert {x.type for x in msgs} == set(SCHEMAS)
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    for x in msgs:
        ours = cdr.encode(x.type, x.fields)
        fields = dict(x.fields)
        if x.type == m.FLOAT64_MULTI_ARRAY:
            fields["data"] = array.array("d", x.fields["data"].tobytes())
        if x.type == m.MARKER_ARRAY:
            fields["markers"] = [dict(mk, points=[dict(zip("xyz", p)) for p in mk["points"]])
                                 for mk in x.fields["markers"]]
        assert ours == bytes(encoders[x.type](fields)), x.topic
        if x.type in to_msg.__globals__["_CONVERTERS"]:
            # rclpy leaves CDR padding uninitialised, so compare it by round trip.
            assert deserialize_message(ours, MSG_CLASSES[x.type]) == to_msg(x), x.topic
        elif x.type == m.MARKER_ARRAY:       # rclpy has the type, not a converter here
            from visualization_msgs.msg import MarkerArray
            back = deserialize_message(ours, MarkerArray)
            assert len(back.markers) == len(x.fields["markers"])
            for got, want in zip(back.markers, x.fields["markers"]):
                assert (got.ns, got.id, got.type, got.action) == (
                    want["ns"], want["id"], want["type"], want["action"])
                assert got.header.frame_id == want["header"]["frame_id"]
                assert got.pose.position.x == want["pose"]["position"]["x"]
                assert [(p.x, p.y, p.z) for p in got.points] == [tuple(p) for p in want["points"]]
                assert [c.r for c in got.colors] == pytest.approx([c["r"] for c in want["colors"]])
                assert (got.text, got.mesh_resource, got.mesh_file.filename) == (
                    want["text"], want["mesh_resource"], want["mesh_file"]["filename"])
                assert [(uv.u, uv.v) for uv in got.uv_coordinates] == [
                    (uv["u"], uv["v"]) for uv in want["uv_coordinates"]]
                assert bytes(got.texture.data) == want["texture"]["data"]
                assert bytes(got.mesh_file.data) == want["mesh_file"]["data"]
                assert (got.texture.format, got.texture.header.frame_id) == (
                    want["texture"]["format"], want["texture"]["header"]["frame_id"])
                assert (got.lifetime.sec, got.lifetime.nanosec, got.frame_locked,
                        got.mesh_use_embedded_materials) == (
                    want["lifetime"]["sec"], want["lifetime"]["nanosec"],
                    want["frame_locked"], want["mesh_use_embedded_materials"])
        else:                                # tf2_msgs: not in these wheels; rosbags has it
            back = jazzy.deserialize_cdr(ours, x.type)
            t = back.transforms[1]
            assert (t.header.frame_id, t.child_frame_id) == ("rig", "right_bearing")
            assert (t.transform.translation.x, t.transform.rotation.w) == (0.55, 0.5)
            assert (t.header.stamp.sec, t.header.stamp.nanosec) == (1, 250_000_000)


def test_schemas_and_hashes_match_installed_jazzy_interfaces():
    from rosbags.typesys import Stores, get_typestore

    jazzy = get_typestore(Stores.ROS2_JAZZY)
    share = Path(sys.prefix) / "share"
    checked_installed = 0
    for type_name, text in SCHEMAS.items():
        pkg, _, name = type_name.split("/")
        ours = [line.split() for line in text.split("=" * 80)[0].splitlines() if line.strip()]
        msg_file = share / pkg / "msg" / f"{name}.msg"
        # Every type against rosbags' own Jazzy store (it has tf2_msgs, which the wheels
        # lack); constants aside, the fields must be the same, and the hash.
        theirs = [line.split() for line in
                  jazzy.generate_msgdef(type_name, ros_version=2)[0].split("=" * 80)[0]
                  .splitlines() if line.strip()]
        def plain(fs):     # rosbags names same-package types in full; so compare bare names
            return [(f[0].split("/")[-1], *f[1:]) for f in fs if "=" not in f[-1]]
        assert plain(ours) == plain(theirs), type_name
        assert TYPE_HASHES[type_name] == jazzy.hash_rihs01(type_name), type_name
        if not msg_file.exists():
            assert pkg == "tf2_msgs", type_name          # the one package the wheels lack
            continue
        checked_installed += 1
        fields = [line.split("#")[0].split() for line in msg_file.read_text().splitlines()]
        fields = [f for f in fields if f]
        assert ours == fields, type_name
        doc = json.loads((share / pkg / "msg" / f"{name}.json").read_text())
        hashes = {h["type_name"]: h["hash_string"] for h in doc["type_hashes"]}
        assert TYPE_HASHES[type_name] == hashes[type_name]
    assert checked_installed == len(SCHEMAS) - 1


def test_bag_layout_metadata_and_readers(tmp_path):
    bag = record(tmp_path, "1", "publish_clock=true", "sensor.noise_stddev=0.2",
                 "sensor.seed=11")
    files = sorted(p.name for p in bag.iterdir())
    assert files == ["bag_0.mcap", "metadata.yaml"]
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["relative_file_paths"] == ["bag_0.mcap"]
    assert info["custom_data"]["bearing_sim.state"] == "complete"
    topics = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    assert set(topics) == set(RIG_TOPICS) | {"/clock", "/tf_static"}
    for name, t in topics.items():
        meta = t["topic_metadata"]
        assert meta["serialization_format"] == "cdr"
        assert meta["offered_qos_profiles"][0]["reliability"] == "reliable"
        # The frames are latched, as tf2's static broadcaster offers them.
        assert meta["offered_qos_profiles"][0]["durability"] == (
            "transient_local" if name == "/tf_static" else "volatile")
        assert meta["type_description_hash"] == TYPE_HASHES[meta["type"]]
    assert topics["/tf_static"]["message_count"] == 1
    assert topics["/bearing_sim/right/accel"]["message_count"] == 50
    assert topics["/bearing_sim/right/imu"]["message_count"] == 200
    assert info["message_count"] == sum(t["message_count"] for t in topics.values())
    # Written by libyaml where PyYAML has it: the same text as PyYAML's own dumper.
    text = (bag / "metadata.yaml").read_text()
    assert text == yaml.safe_dump({"rosbag2_bagfile_information": info}, sort_keys=False)

    via_rosbags = rosbags_messages(bag)
    via_mcap = mcap_messages(bag)
    assert len(via_rosbags) == len(via_mcap) == info["message_count"]
    counts = {}
    for topic, kind, _, _ in via_rosbags:
        counts[topic] = counts.get(topic, 0) + 1
        assert kind == (RIG_TOPICS.get(topic) or {"/clock": "rosgraph_msgs/msg/Clock",
                                                  "/tf_static": m.TF_MESSAGE}[topic])
    assert counts == {n: t["message_count"] for n, t in topics.items()}

    # Decoded samples equal the session's own arrays.
    session = Session(paper_config(publish_clock=True, sensor__noise_stddev=0.2,
                                   sensor__seed=11))
    truth = concatenate(session.run(1.0))
    for source in (via_rosbags, via_mcap):
        for channel in ("right/accel", "left/velocity", "right/displacement"):
            t0, seq, samples = block_arrays(source, f"/bearing_sim/{channel}")
            assert np.array_equal(samples, truth[channel])
            assert np.array_equal(seq, np.arange(50))
            assert np.allclose(np.diff(t0), 960 / 48000, rtol=0, atol=1e-12)
    log_times = [t for topic, _, t, _ in via_mcap if topic == "/bearing_sim/right/accel"]
    assert log_times == [int(round((k + 1) * 0.02 * 1e9)) for k in range(50)]


def test_metadata_record_regenerates_the_config(tmp_path):
    from bearing_sim_ros.rig.config import loads
    bag = record(tmp_path, "0.2", "fault.diameter=7e-4", "sensor.seed=4")
    b = open_bag(bag)
    b.scan()
    assert b.cut == ""
    cfg = loads(b.metadata["config"])
    assert cfg == paper_config(fault__diameter=7e-4, sensor__seed=4)
    assert b.metadata["seed"] == "4" and b.metadata["version"] == cli.__version__


def test_rerun_mcap_check_accepts_the_file(tmp_path):
    rerun = Path(sys.executable).parent / "rerun"
    if not rerun.exists():
        rerun = shutil.which("rerun")
    assert rerun, "the rerun CLI ships in rerun-sdk, which make installs"
    bag = record(tmp_path, "0.5")
    res = subprocess.run([str(rerun), "mcap", "check", str(bag / "bag_0.mcap")],
                         capture_output=True, text=True, timeout=bound(120))
    assert res.returncode == 0, res.stdout + res.stderr
    assert "/bearing_sim/right/accel" in res.stdout


def test_rotation_by_size_and_duration(tmp_path):
    bag = record(tmp_path, "2", "record_max_bytes=3000000", name="bysize")
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    names = info["relative_file_paths"]
    assert len(names) >= 3 and names == [f"bysize_{i}.mcap" for i in range(len(names))]
    assert sum(f["message_count"] for f in info["files"]) == info["message_count"]
    msgs = rosbags_messages(bag)
    assert len(msgs) == info["message_count"]
    t0, seq, _ = block_arrays(msgs, "/bearing_sim/left/accel")
    assert np.array_equal(seq, np.arange(100))        # nothing lost at the seams
    bag2 = record(tmp_path, "2", "record_max_duration=0.5", name="bytime")
    info2 = yaml.safe_load((bag2 / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert len(info2["files"]) >= 3
    for f in info2["files"][:-1]:
        assert f["duration"]["nanoseconds"] >= 0.5e9
    # Each file carries the config, so each can be regenerated on its own.
    assert all(b"bearing_sim" in (bag2 / f["path"]).read_bytes()[:4096] for f in info2["files"])


def test_metadata_yaml_of_a_long_split_recording_is_exact_at_every_refresh(tmp_path):
    # A long recording splits into many files. metadata.yaml lists them all, but a
    # refresh only dumps the open file: the finished files' lines are dumped once, when
    # each file ends. The text must equal a whole dump at every refresh, with a bag
    # name PyYAML has to quote and fold.
    from bearing_sim_ros.io.recorder import BagRecorder
    name = "soak: run " + "with a long name " * 6
    rec = BagRecorder(tmp_path / name, {"config": "x"}, chunk_size=4096, max_bytes=16 * 1024)
    path = tmp_path / name / "metadata.yaml"
    payload = bytes(range(256)) * 8
    seen = set()
    counts = {"/a": 0, "/b": 0}
    for i in range(400):
        topic = "/a" if i % 3 else "/b"
        rec.write(topic, "std_msgs/msg/Float64MultiArray", 1.0 + i * 0.01, payload)
        counts[topic] += 1
        if len(rec.files) not in seen:                  # the refresh after each split
            seen.add(len(rec.files))
            text = path.read_text()
            info = yaml.safe_load(text)["rosbag2_bagfile_information"]
            assert text == yaml.dump({"rosbag2_bagfile_information": info},
                                     Dumper=yaml.SafeDumper, sort_keys=False)
            k = len(rec.files)
            assert info["relative_file_paths"] == [f"{name}_{j}.mcap" for j in range(k)]
            assert [f["path"] for f in info["files"]] == info["relative_file_paths"]
            assert info["custom_data"]["bearing_sim.state"] == "recording"
    assert len(seen) >= 20
    # A finished file keeps only its name, times and count, not its writer or buffer.
    assert all(f.writer is None and f.stream is None for f in rec.files[:-1])
    rec.close()
    text = path.read_text()
    info = yaml.safe_load(text)["rosbag2_bagfile_information"]
    assert text == yaml.dump({"rosbag2_bagfile_information": info}, Dumper=yaml.SafeDumper,
                             sort_keys=False)
    assert info["custom_data"]["bearing_sim.state"] == "complete"
    assert len(info["files"]) == len(rec.files)
    assert info["message_count"] == 400 == sum(f["message_count"] for f in info["files"])
    assert {t["topic_metadata"]["name"]: t["message_count"]
            for t in info["topics_with_message_count"]} == counts
    assert info["starting_time"]["nanoseconds_since_epoch"] == 1_000_000_000
    assert info["duration"]["nanoseconds"] == 3_990_000_000
    # Files follow each other in time (a split at the very end leaves an empty last file).
    starts = [f["starting_time"]["nanoseconds_since_epoch"] for f in info["files"]
              if f["message_count"]]
    assert starts == sorted(starts) and starts[0] == 1_000_000_000
    assert all(f["message_count"] for f in info["files"][:-1])
    bag = open_bag(tmp_path / name)
    got = list(bag.messages())
    assert bag.cut == "" and len(got) == 400
    assert [m.log_time for m in got] == [int(round((1.0 + i * 0.01) * 1e9)) for i in range(400)]


def test_regenerate_is_bit_identical(tmp_path):
    bag = record(tmp_path, "0.6", "sensor.noise_stddev=0.5", "publish_clock=true")
    out = tmp_path / "again"
    assert cli.main(["regenerate", str(bag), str(out)]) == 0
    a, b = list(open_bag(bag).messages()), list(open_bag(out).messages())
    assert [(x.topic, x.log_time, x.data) for x in a] == [(x.topic, x.log_time, x.data)
                                                         for x in b]


def test_recording_refuses_existing_or_impossible_paths(tmp_path):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("keep me")
    for target, message in ((tmp_path / "full", "exists and is not"),
                            (tmp_path / "no" / "such", "does not exist")):
        res = subprocess.run([sys.executable, "-m", "bearing_sim_ros.cli", "simulate",
                              "--config", str(PAPER), "-d", "0.1", "-q", "--record",
                              str(target)], capture_output=True, text=True, timeout=bound(120))
        assert res.returncode == 2 and message in res.stderr and str(target) in res.stderr
    assert (tmp_path / "full" / "x").read_text() == "keep me"
