"""The bag reader's own checks, one by one, on small files made for each (io/bag.py): the
quick footer check, the summary section's bounds, the declared time range, where the
topics come from, and the message counts metadata.yaml must match."""

from __future__ import annotations

import re
import zlib
from pathlib import Path
from types import SimpleNamespace

import pytest
from mcap.writer import CompressionType, Writer

from bearing_sim_ros.io import bag as bagmod
from bearing_sim_ros.io.bag import Bag

ROOT = Path(__file__).resolve().parents[1]
MAGIC = b"\x89MCAP0\r\n"
TAIL = 37                        # footer record (1 + 8 + 20) and the closing magic


def small_mcap(path: Path, topics=("/x",), per_topic=10) -> Path:
    """An uncompressed MCAP with ``per_topic`` messages on each topic, CRCs on."""
    with open(path, "wb") as f:
        w = Writer(f, chunk_size=300, compression=CompressionType.NONE)
        w.start(profile="ros2", library="test")
        sid = w.register_schema("std_msgs/msg/Float64", "ros2msg", b"float64 data\n")
        ids = [w.register_channel(t, "cdr", sid) for t in topics]
        for k in range(per_topic):
            for c in ids:
                w.add_message(c, log_time=k, publish_time=k, data=b"\x00\x01\x00\x00" + bytes(8))
        w.finish()
    return path


def bag_of(path: Path, **info) -> Bag:
    return Bag(path=path.parent, files=[path], yaml_info=info)


def with_footer(path: Path, summary_start: int) -> Path:
    """The same file with the footer's summary_start replaced."""
    data = bytearray(path.read_bytes())
    data[-TAIL + 9:-TAIL + 17] = summary_start.to_bytes(8, "little")
    out = path.with_name(f"footer_{summary_start}.mcap")
    out.write_bytes(bytes(data))
    return out


# -- quick_check: metadata.yaml and the footers alone ------------------------------------


def test_the_quick_check_reads_each_files_footer(tmp_path):
    good = small_mcap(tmp_path / "a.mcap")
    assert bag_of(good).quick_check() == ""
    data = good.read_bytes()
    assert data[-TAIL] == 0x02 and data.endswith(MAGIC)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:-1])
    assert bag_of(cut).quick_check() == "cut.mcap ends without a footer (truncated)"
    other = tmp_path / "other.mcap"
    other.write_bytes(data[:-TAIL] + b"\x03" + data[-TAIL + 1:])     # not a footer's opcode
    assert bag_of(other).quick_check() == "other.mcap ends without a footer (truncated)"
    # A footer without a summary: the writer never wrote its index.
    assert bag_of(with_footer(good, 0)).quick_check() == "footer_0.mcap has no index (the " \
                                                          "recorder was killed)"
    # Only the eight bytes of summary_start say so, the lowest one included.
    assert bag_of(with_footer(good, 1)).quick_check() == ""
    noindex = bytearray(with_footer(good, 0).read_bytes())
    noindex[-TAIL + 17] = 0x05                   # summary_offset_start, the next field
    (tmp_path / "offset.mcap").write_bytes(bytes(noindex))
    assert "has no index" in bag_of(tmp_path / "offset.mcap").quick_check()
    tiny = tmp_path / "tiny.mcap"
    tiny.write_bytes(MAGIC)                      # shorter than a footer: seek fails
    assert bag_of(tiny).quick_check().startswith("tiny.mcap: ")
    # Every file is checked, in order; a recording that never finished says so first.
    assert bag_of(good).quick_check() == ""
    two = Bag(path=tmp_path, files=[good, cut], yaml_info={})
    assert two.quick_check() == "cut.mcap ends without a footer (truncated)"
    running = bag_of(good, custom_data={"bearing_sim.state": "recording"})
    assert running.quick_check().startswith("metadata.yaml says the recording never finished")


# -- the summary section's CRC and bounds ------------------------------------------------


def test_the_summary_check_reads_only_a_summary_inside_the_file(tmp_path, monkeypatch):
    path = small_mcap(tmp_path / "s.mcap")
    end = path.stat().st_size - len(MAGIC) - 4

    def damage(start, crc=1):
        return Bag._summary_damage(path, SimpleNamespace(summary_start=start, summary_crc=crc))

    data = path.read_bytes()
    assert damage(0) == "" and damage(5, crc=0) == ""        # no summary, or no CRC to check
    right = zlib.crc32(data[100:end])
    assert damage(100, crc=right) == ""
    assert damage(100, crc=right ^ 1).startswith("summary section CRC mismatch")
    assert damage(1).startswith("summary section CRC mismatch")      # the first byte: inside
    assert damage(end).startswith("summary section CRC mismatch")    # the last place: inside
    assert damage(end + 1) == f"summary start {end + 1} lies outside the file"
    assert damage(-1) == "summary start -1 lies outside the file"
    # Never more than the largest chunk is read for it.
    monkeypatch.setattr(bagmod, "MAX_CHUNK_BYTES", end - 1)
    assert damage(1).startswith("summary section CRC mismatch")      # end - 1 bytes: allowed
    monkeypatch.setattr(bagmod, "MAX_CHUNK_BYTES", end - 2)
    assert damage(1) == "summary start 1 lies outside the file"


# -- the time range a finished recording declares ------------------------------------------


def test_the_declared_time_range_of_a_finished_recording(tmp_path):
    def declared(start, span, state="complete"):
        return Bag(path=tmp_path, files=[], yaml_info={
            "custom_data": {"bearing_sim.state": state},
            "starting_time": {"nanoseconds_since_epoch": start},
            "duration": {"nanoseconds": span}}).time_range()

    assert declared(10, 5) == (10, 15)
    assert declared(10, 0) == (10, 10)           # one instant
    assert declared(0, 5) == (0, 5)              # from the epoch itself
    assert declared(10, -1) is None and declared(-1, 5) is None
    assert declared(10, 5, state="recording") is None          # lags the data
    assert Bag(path=tmp_path, files=[], yaml_info={
        "custom_data": {"bearing_sim.state": "complete"}}).time_range() is None


# -- where the topics come from ----------------------------------------------------------


def test_topics_come_from_metadata_yaml_and_skip_its_bad_entries(tmp_path):
    path = small_mcap(tmp_path / "t.mcap", topics=("/a", "/b"))
    entries = [{"topic_metadata": {"name": 5, "type": "std_msgs/msg/Float64"}},   # not a name
               {"no": "metadata"},                                               # KeyError
               "a plain string",                                                 # TypeError
               {"topic_metadata": {"name": "/y", "type": "std_msgs/msg/Float64"}}]
    b = bag_of(path, topics_with_message_count=entries)
    assert b.topics() == {"/y": "std_msgs/msg/Float64"}


def test_without_metadata_yaml_topics_come_from_the_summary_or_else_the_records(tmp_path):
    indexed = small_mcap(tmp_path / "i.mcap", topics=("/a", "/b"))
    want = {"/a": "std_msgs/msg/Float64", "/b": "std_msgs/msg/Float64"}
    assert bag_of(indexed).topics() == want
    assert bag_of(indexed, topics_with_message_count=[]).topics() == want
    # One of the rig's files cut before its summary: the schema and channel records in
    # its chunks, as far as they are whole (its first chunk of 64 kB here).
    from bearing_sim_ros import cli
    from conftest import PAPER

    rec = tmp_path / "rig"
    assert cli.main(["simulate", "--config", str(PAPER), "-d", "0.5", "-q", "--record",
                     str(rec), "--set", "record_chunk_size=65536"]) == 0
    whole = bag_of(rec / "rig_0.mcap").topics()
    assert whole["/bearing_sim/right/accel"] == "std_msgs/msg/Float64MultiArray"
    data = (rec / "rig_0.mcap").read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:len(data) // 2])
    assert bag_of(cut).topics() == whole
    # Within its first records only: none of them is a channel.
    assert bagmod.Bag._topics_from_records(cut, most=2) == {}
    assert bagmod.Bag._topics_from_records(cut) == whole


# -- counts metadata.yaml must match ---------------------------------------------------------


def finished(path: Path, topics, total):
    return bag_of(path, custom_data={"bearing_sim.state": "complete"},
                  topics_with_message_count=topics, message_count=total)


def entry(name, count):
    return {"topic_metadata": {"name": name, "type": "std_msgs/msg/Float64"},
            "message_count": count}


def test_every_declared_count_is_checked_and_each_mismatch_named(tmp_path):
    path = small_mcap(tmp_path / "c.mcap", topics=("/a", "/b"))
    b = finished(path, [entry("/a", 10), entry("/b", 10)], 20)
    assert b.scan() == 20 and b.damage == [] and b.cut == ""
    long_name = "/" + "n" * 100
    b = finished(path, [{"message_count": 3}, entry("/a", 11), entry(long_name, 2),
                        entry("/b", 10)], 21)
    b.scan()
    assert b.damage == [
        "metadata.yaml: a topic entry without name or message_count",
        "metadata.yaml declares 11 messages on '/a'; the files hold 10",
        f"metadata.yaml declares 2 messages on {long_name[:80]!r}; the files hold 0",
        "metadata.yaml declares 21 messages in all; the files hold 20"]


def test_a_recording_metadata_yaml_calls_unfinished_is_cut_after_reading(tmp_path):
    path = small_mcap(tmp_path / "r.mcap")
    b = bag_of(path, custom_data={"bearing_sim.state": "recording"})
    assert b.scan() == 10
    assert b.cut.startswith("metadata.yaml says the recording never finished")
    assert bag_of(path).scan() == 10 and bag_of(path).cut == ""


# -- the documented limits are the reader's ----------------------------------------------


def test_the_size_limits_are_the_documented_ones():
    text = (ROOT / "docs" / "security.md").read_text()
    mib = int(re.search(r"the (\d+) MiB `metadata.yaml`", text).group(1))
    assert bagmod.MAX_METADATA_BYTES == mib << 20
    gib, extra = map(int, re.search(r"the (\d+) GiB \+ (\d+) MiB chunk", text).groups())
    assert bagmod.MAX_CHUNK_BYTES == (gib << 30) + (extra << 20)


# -- opening: which files, and what metadata.yaml may name -----------------------------------


def test_a_directory_without_metadata_yaml_is_its_mcap_files_in_order_each_checked(tmp_path):

    from bearing_sim_ros.io.bag import BagError, open_bag

    d = tmp_path / "d"
    d.mkdir()
    with pytest.raises(BagError, match="not a bag directory"):
        open_bag(d)
    for name in ("b.mcap", "a.mcap"):
        small_mcap(d / name)
    assert [f.name for f in open_bag(d).files] == ["a.mcap", "b.mcap"]
    (d / "c.mcap").write_bytes(b"not an mcap")
    with pytest.raises(BagError, match=r"c.mcap' is not an MCAP file \(bad magic\)"):
        open_bag(d)


@pytest.mark.parametrize("names, why", [
    ("[]", "relative_file_paths is not a list of files"),
    ("x.mcap", "relative_file_paths is not a list of files"),
    ("[../x.mcap]", "entry '../x.mcap' is not a file name inside the bag"),
    ("[sub/x.mcap]", "entry 'sub/x.mcap' is not a file name inside the bag"),
    ("['a\\\\b.mcap']", "is not a file name inside the bag"),
    ("['..']", "entry '..' is not a file name inside the bag"),
    ("['']", "entry '' is not a file name inside the bag"),
    ("[5]", "entry '5' is not a file name inside the bag"),
    ("[ok.mcap, ../x.mcap]", "entry '../x.mcap' is not a file name inside the bag"),
    ("['" + "n" * 100 + "/x']", "entry '" + "n" * 80 + "' is not a file"),
])
def test_metadata_yaml_may_name_only_files_inside_the_bag(tmp_path, names, why):

    from bearing_sim_ros.io.bag import BagError, open_bag

    small_mcap(tmp_path / "ok.mcap")
    (tmp_path / "metadata.yaml").write_text(
        "rosbag2_bagfile_information:\n  storage_identifier: mcap\n"
        f"  relative_file_paths: {names}\n")
    with pytest.raises(BagError) as got:
        open_bag(tmp_path)
    assert why in str(got.value) and "not a rosbag2 metadata file" in str(got.value)


def test_every_file_metadata_yaml_names_is_checked(tmp_path):

    from bearing_sim_ros.io.bag import BagError, open_bag

    small_mcap(tmp_path / "a.mcap")
    (tmp_path / "b.mcap").write_bytes(b"junk" * 4)
    (tmp_path / "metadata.yaml").write_text(
        "rosbag2_bagfile_information:\n  storage_identifier: mcap\n"
        "  relative_file_paths: [a.mcap, b.mcap]\n")
    with pytest.raises(BagError, match="b.mcap' is not an MCAP file"):
        open_bag(tmp_path)
    (tmp_path / "metadata.yaml").write_text(
        "rosbag2_bagfile_information:\n  storage_identifier: mcap\n"
        "  relative_file_paths: [a.mcap, gone.mcap]\n")
    with pytest.raises(BagError, match="gone.mcap': No such file or directory"):
        open_bag(tmp_path)


# -- reading: where a damaged file ends, and whose events count -----------------------------


def test_a_file_damaged_after_some_messages_keeps_them_and_says_how_many(tmp_path):
    good = small_mcap(tmp_path / "g.mcap", per_topic=40)
    data = good.read_bytes()
    # Damage the opcode of the record after the first chunk: everything before is read.
    from test_integrity import records

    chunks = [(at, c, ln) for at, op, c, ln in records(data) if op == 0x06]
    at, c, ln = chunks[1]
    bad = bytearray(data)
    bad[at + 1:at + 9] = (1 << 62).to_bytes(8, "little")          # an absurd length
    (tmp_path / "d.mcap").write_bytes(bytes(bad))
    b = bag_of(tmp_path / "d.mcap")
    n = b.scan()
    assert 0 < n < 40
    assert re.fullmatch(rf"d\.mcap is damaged after {n} messages \(.{{1,200}}\); the messages "
                        r"before are intact", b.cut)
    assert n == sum(b._counts.values())


def test_events_count_from_the_first_file_only_and_the_config_from_the_first_found(tmp_path):
    from mcap.writer import Writer as W

    def with_meta(path, config, event):
        with open(path, "wb") as f:
            w = W(f, chunk_size=300, compression=CompressionType.NONE)
            w.start(profile="ros2", library="test")
            w.add_metadata("bearing_sim", {"config": config})
            w.add_metadata("bearing_sim.event", {"at": event})
            w.finish()
        return path

    a, b = with_meta(tmp_path / "a.mcap", "first", "1"), with_meta(tmp_path / "b.mcap",
                                                                    "second", "2")
    bag = Bag(path=tmp_path, files=[a, b], yaml_info={})
    bag.scan()
    assert bag.metadata == {"config": "first"}
    assert bag.events == [{"at": "1"}]


# -- log times a replay must not wait for ----------------------------------------------------


def test_the_pacer_names_the_first_three_bad_log_times_and_counts_them_all():
    from bearing_sim_ros.io.bag import BagMessage, Pacer

    p = Pacer(time_range=(1_000_000_000, 9_000_000_000))
    times = [2_000_000_000, 500_000_000, 1_500_000_000, 9_500_000_000, 6_000_000_000,
             9_600_000_000]
    verdicts = [p.good(BagMessage("/x", "t", t, b"")) for t in times]
    assert verdicts == [True, False, False, False, True, False]
    assert p.anomalies == 4 and p.examples == [
        "/x at log time 0.500000 s: outside the recorded range 1.000..9.000 s",
        "/x at log time 1.500000 s: earlier than the message before (2.000 s)",
        "/x at log time 9.500000 s: outside the recorded range 1.000..9.000 s"]
    assert p.report() == ("4 messages with damaged log times were sent without waiting (e.g. "
                          + "; ".join(p.examples) + ")")


def test_a_message_read_is_plain_frozen_data():
    from bearing_sim_ros.io.bag import BagMessage

    m = BagMessage("/x", "std_msgs/msg/Float64", 5, b"\x00")
    with pytest.raises(AttributeError):
        m.log_time = 6
    assert m == BagMessage("/x", "std_msgs/msg/Float64", 5, b"\x00")


def test_a_file_that_ends_at_a_record_boundary_before_its_footer_is_cut(tmp_path):
    """No DataEnd, no footer, but every record whole: every message is read, and the
    reader's end of file is reported as the cut."""
    from test_integrity import records

    data = small_mcap(tmp_path / "w.mcap").read_bytes()
    chunks = [at + 9 + ln for at, op, _, ln in records(data) if op == 0x06]
    (tmp_path / "cut.mcap").write_bytes(data[:chunks[-1]])
    b = bag_of(tmp_path / "cut.mcap")
    n = b.scan()
    assert n == 10
    assert b.cut == ("cut.mcap is damaged after 10 messages (EndOfFile); the messages before "
                     "are intact")
