"""Each integrity check of the bag reader, by a corruption only it catches, and the
documented size and time limits just inside and just outside."""

from __future__ import annotations

import errno
import re
import shutil
import struct
from pathlib import Path

import pytest
import yaml
from mcap.writer import CompressionType, Writer

from bearing_sim_ros import cli
from bearing_sim_ros.rig.config import KNOWN_KEYS
from bearing_sim_ros.io import bag as bagmod
from bearing_sim_ros.io import recorder
from bearing_sim_ros.io.bag import BagError, BagMessage, Pacer, open_bag

from conftest import PAPER

ROOT = Path(__file__).resolve().parents[1]
MAGIC = b"\x89MCAP0\r\n"
CHUNK, METADATA, DATA_END, STATISTICS, FOOTER = 0x06, 0x0C, 0x0F, 0x0B, 0x02


def security_text() -> str:
    """docs/security.md with its line breaks folded, for the documented limits."""
    return " ".join((ROOT / "docs" / "security.md").read_text().split())


def records(data: bytes):
    """(offset, opcode, content offset, content length) of every top-level record."""
    at = len(MAGIC)
    while at < len(data) - len(MAGIC):
        op, length = data[at], struct.unpack_from("<Q", data, at + 1)[0]
        yield at, op, at + 9, length
        at += 9 + length


@pytest.fixture(scope="module")
def intact(tmp_path_factory):
    """A 1 s recording of the paper case, and its messages per topic."""
    bag = tmp_path_factory.mktemp("integrity") / "bag"
    assert cli.main(["simulate", "--config", str(PAPER), "-d", "1", "-q", "--record",
                     str(bag), "--set", "record_chunk_size=65536"]) == 0
    b = open_bag(bag)
    n = b.scan()
    assert b.damage == [] and b.cut == "" and n > 300
    return bag, n


def copy(bag, tmp_path, edit_mcap=None, edit_yaml=None):
    d = tmp_path / "bag"
    shutil.copytree(bag, d)
    mcap = d / "bag_0.mcap"
    if edit_mcap:
        data = bytearray(mcap.read_bytes())
        edit_mcap(data)
        mcap.write_bytes(bytes(data))
    if edit_yaml:
        (d / "metadata.yaml").write_text(edit_yaml((d / "metadata.yaml").read_text()))
    b = open_bag(d)
    return b, b.scan()


def test_a_damaged_chunk_is_reported_by_its_crc_and_only_its_messages_are_lost(intact,
                                                                             tmp_path):
    bag, n = intact

    def flip(data):
        chunks = [(c, ln) for _, op, c, ln in records(data) if op == CHUNK]
        c, ln = chunks[3]
        data[c + ln - 100] ^= 0x01      # one bit of a sample, deep in the fourth chunk

    b, got = copy(bag, tmp_path, flip)
    # The chunk's own CRC names it; the data-section CRC would only say "somewhere".
    assert len(b.damage) == 1
    assert re.fullmatch(r"bag_0\.mcap: chunk of log times \d+\.\.\d+ ns skipped: CRC mismatch",
                        b.damage[0])
    assert 0 < n - got < n // 5
    assert b.cut == ""


def test_a_changed_config_value_between_the_chunks_is_reported_by_the_data_crc(intact,
                                                                            tmp_path):
    bag, n = intact

    def change(data):
        meta = [(c, ln) for _, op, c, ln in records(data) if op == METADATA]
        c, ln = meta[0]                         # the bearing_sim record: the config
        text = bytes(data[c:c + ln])
        at = text.index(b"disk_mass: 32.1")
        data[c + at + len("disk_mass: 32.")] = ord("7")     # still parses: 32.7 kg

    b, got = copy(bag, tmp_path, change)
    assert "disk_mass: 32.7" in b.metadata["config"]       # the reader saw the new value
    assert got == n                                         # every message is intact
    assert len(b.damage) == 1 and b.damage[0].startswith("bag_0.mcap: data section CRC "
                                                         "mismatch")


def test_a_changed_statistic_in_the_summary_is_reported_by_the_summary_crc(intact, tmp_path):
    bag, n = intact

    def change(data):
        (c, _ln), = [(c, ln) for _, op, c, ln in records(data) if op == STATISTICS]
        data[c] ^= 0x04                          # message_count, still a plain integer

    b, got = copy(bag, tmp_path, change)
    assert got == n
    assert len(b.damage) == 1
    assert b.damage[0].startswith("bag_0.mcap: summary section CRC mismatch")


def test_metadata_yaml_counts_that_parse_but_lie_are_reported(intact, tmp_path):
    bag, n = intact

    def lie(text):
        info = yaml.safe_load(text)
        topics = info["rosbag2_bagfile_information"]["topics_with_message_count"]
        accel = next(t for t in topics if t["topic_metadata"]["name"] ==
                     "/bearing_sim/right/accel")
        accel["message_count"] += 1
        return yaml.safe_dump(info, sort_keys=False)

    b, got = copy(bag, tmp_path, edit_yaml=lie)
    assert got == n
    assert b.damage == [
        "metadata.yaml declares 51 messages on '/bearing_sim/right/accel'; the files hold 50"]

    def total(text):
        return text.replace(f"  message_count: {n}\n", f"  message_count: {n - 1}\n", 1)

    b, _ = copy(bag, tmp_path / "total", edit_yaml=total)
    assert b.damage == [f"metadata.yaml declares {n - 1} messages in all; the files hold {n}"]


# -- documented limits, just inside and just outside ---------------------------------------


def test_a_log_time_jump_of_the_documented_limit_is_waited_for_and_one_more_ns_is_not():
    text = (ROOT / "docs" / "security.md").read_text()
    seconds = float(re.search(r"jumping more than (\d+(?:\.\d+)?) s", text).group(1))
    assert bagmod.MAX_JUMP_NS == int(seconds * 1e9)
    p = Pacer()
    t = 1_000_000_000
    assert p.good(BagMessage("/a", "x", t, b""))
    assert p.good(BagMessage("/a", "x", t + bagmod.MAX_JUMP_NS, b""))      # just inside
    t += bagmod.MAX_JUMP_NS
    assert not p.good(BagMessage("/a", "x", t + bagmod.MAX_JUMP_NS + 1, b""))  # just outside
    assert p.anomalies == 1 and "5.000 s after the message before" in p.examples[0]
    assert p.good(BagMessage("/a", "x", t, b""))          # the same time again is not a jump
    assert not p.good(BagMessage("/a", "x", t - 1, b""))  # but earlier is
    ranged = Pacer(time_range=(10, 20))
    assert ranged.good(BagMessage("/a", "x", 10, b"")) and ranged.good(BagMessage("/a", "x", 20,
                                                                                   b""))
    assert not ranged.good(BagMessage("/a", "x", 21, b""))
    assert not Pacer(time_range=(10, 20)).good(BagMessage("/a", "x", 9, b""))


def _small_mcap(path: Path, chunks: int = 3) -> None:
    """An MCAP of ``chunks`` uncompressed chunks of 10 messages each, CRCs on."""
    with open(path, "wb") as f:
        w = Writer(f, chunk_size=300, compression=CompressionType.NONE)
        w.start(profile="ros2", library="test")
        sid = w.register_schema("std_msgs/msg/Float64", "ros2msg", b"float64 data\n")
        cid = w.register_channel("/x", "cdr", sid)
        for k in range(10 * chunks):
            w.add_message(cid, log_time=k, publish_time=k, data=b"\x00\x01\x00\x00" + bytes(8))
        w.finish()


def _declare_uncompressed(path: Path, size: int) -> tuple[int, int]:
    """Set the second chunk's declared uncompressed size (the first holds the schema and
    channel); the data CRC is turned off (0) so only the size check can object. Returns
    the log times of that chunk's first and last message."""
    data = bytearray(path.read_bytes())
    recs = list(records(data))
    c = [c for _, op, c, _ in recs if op == CHUNK][1]
    struct.pack_into("<Q", data, c + 16, size)
    (end,) = [c for _, op, c, _ in recs if op == DATA_END]
    struct.pack_into("<I", data, end, 0)
    path.write_bytes(bytes(data))
    return struct.unpack_from("<QQ", data, c)


def test_a_chunk_declaring_the_largest_documented_size_is_read_and_one_byte_more_is_not(
        tmp_path):
    # The recorder's largest chunk is the documented bound of record_chunk_size; the
    # reader allows that plus 1 MiB of headroom, and not a byte more.
    assert bagmod.MAX_CHUNK_BYTES == KNOWN_KEYS["record_chunk_size"]["le"] + (1 << 20)
    text = security_text()
    gib, mib = map(int, re.search(r"the (\d+) GiB \+ (\d+) MiB chunk", text).groups())
    assert bagmod.MAX_CHUNK_BYTES == (gib << 30) + (mib << 20)
    for size, skipped in ((bagmod.MAX_CHUNK_BYTES, False), (bagmod.MAX_CHUNK_BYTES + 1, True)):
        path = tmp_path / f"{size}.mcap"
        _small_mcap(path)
        first, last = _declare_uncompressed(path, size)
        b = open_bag(path)
        got = b.scan()
        if skipped:
            assert b.damage == [f"{path.name}: chunk of log times {first}..{last} ns skipped: "
                                f"declares {size} bytes uncompressed (more than "
                                f"{bagmod.MAX_CHUNK_BYTES})"]
            assert got == 30 - (last - first + 1) and 0 < last - first < 20
        else:
            assert b.damage == [] and got == 30


def test_a_record_at_the_size_limit_is_read_and_one_byte_over_is_reported(tmp_path,
                                                                          monkeypatch):
    # The documented bound is the constant the reader uses, and the chunk bound too.
    text = security_text()
    gib, mib = map(int, re.search(r"no record over (\d+) GiB \+ (\d+) MiB is read", text).groups())
    assert bagmod.MAX_RECORD_BYTES == (gib << 30) + (mib << 20) == bagmod.MAX_CHUNK_BYTES
    path = tmp_path / "x.mcap"
    _small_mcap(path)
    data = path.read_bytes()
    largest = max(ln for _, _, _, ln in records(data))
    monkeypatch.setattr(bagmod, "MAX_RECORD_BYTES", largest)          # just inside
    b = open_bag(path)
    assert b.scan() == 30 and b.damage == [] and b.cut == ""
    monkeypatch.setattr(bagmod, "MAX_RECORD_BYTES", largest - 1)      # just outside
    b = open_bag(path)
    with pytest.raises(BagError, match=f"length {largest} that exceeds limit {largest - 1}"):
        b.scan()            # the first chunk is the largest: nothing before it to keep


def test_metadata_yaml_of_the_size_limit_opens_and_one_byte_more_is_refused(intact, tmp_path):
    bag, _ = intact
    mib = int(re.search(r"`metadata.yaml` is limited to (\d+) MiB", security_text())[1])
    assert bagmod.MAX_METADATA_BYTES == mib << 20
    d = tmp_path / "bag"
    shutil.copytree(bag, d)
    text = (d / "metadata.yaml").read_text()
    pad = bagmod.MAX_METADATA_BYTES - len(text.encode()) - 1
    (d / "metadata.yaml").write_text(text + "#" + "x" * pad)      # exactly the limit
    assert (d / "metadata.yaml").stat().st_size == bagmod.MAX_METADATA_BYTES
    assert open_bag(d).files
    (d / "metadata.yaml").write_text(text + "#" + "x" * (pad + 1))
    with pytest.raises(BagError, match=f"more than {bagmod.MAX_METADATA_BYTES}"):
        open_bag(d)


def test_recording_stops_below_the_free_space_floor_and_not_at_it(tmp_path, monkeypatch):
    floor = KNOWN_KEYS["record_min_free_bytes"]
    default = 256 * 2 ** 20
    from bearing_sim_ros.rig.config import Config
    assert Config().rig.record_min_free_bytes == default and floor["ge"] == 0
    rec = recorder.BagRecorder(tmp_path / "bag", {"config": "x"})
    sink = recorder.RecordingSink(rec, min_free_bytes=default)
    monkeypatch.setattr(recorder, "free_bytes", lambda path: default)       # at the floor
    sink.check_space()
    assert sink.free == default
    monkeypatch.setattr(recorder, "free_bytes", lambda path: default - 1)   # one byte under
    with pytest.raises(recorder.RecorderError) as info:
        sink.check_space()
    assert info.value.errno == errno.ENOSPC
    assert f"below record_min_free_bytes = {default}" in str(info.value)
    rec.close()
