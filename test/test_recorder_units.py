"""BagRecorder's and RecordingSink's own rules, each by itself: the provisional trailer,
what every file's metadata record says, when metadata.yaml is rewritten, how often the
free space is read, which paths may become a recording, and a failure while closing."""

from __future__ import annotations

import errno
import io
import mmap
import os
import re
import subprocess
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from mcap.records import DataEnd, Footer
from mcap.stream_reader import StreamReader

from bearing_sim_ros.rig.config import Config
from bearing_sim_ros.io import recorder
from bearing_sim_ros.io.recorder import (BagRecorder, RecorderError, RecordingSink,
                                         check_record_path, path_under_root)

from conftest import paper_config

ROOT = Path(__file__).resolve().parents[1]
TYPE = "std_msgs/msg/Float64MultiArray"
PAYLOAD = bytes(range(256)) * 8


def test_the_provisional_trailer_declares_no_summary_and_no_crc():
    records = list(StreamReader(io.BytesIO(recorder.MAGIC + recorder.TRAILER),
                                skip_magic=False).records)
    end, footer = [r for r in records if isinstance(r, (DataEnd, Footer))]
    assert end.data_section_crc == 0                         # 0: not computed (spec)
    assert (footer.summary_start, footer.summary_offset_start, footer.summary_crc) == (0, 0, 0)
    assert recorder.TRAILER.endswith(recorder.MAGIC)


def test_every_file_s_metadata_record_names_its_own_index(tmp_path):
    rec = BagRecorder(tmp_path / "bag", {"config": "x", "seed": 7}, chunk_size=4096,
                      max_bytes=16 * 1024)
    for i in range(60):
        rec.write("/a", TYPE, 1.0 + i * 0.01, PAYLOAD)
    rec.close()
    assert len(rec.files) >= 3
    for k, f in enumerate(rec.files):
        with open(tmp_path / "bag" / f.name, "rb") as fh:
            meta = [m for m in make_reader(fh).iter_metadata() if m.name == "bearing_sim"]
        assert [m.metadata for m in meta] == [{"config": "x", "seed": "7",
                                               "file_index": str(k)}]


class Clock:
    def __init__(self):
        self.t = 1000.0

    def __call__(self):
        return self.t


def test_metadata_yaml_is_rewritten_at_most_once_a_period_between_new_topics(tmp_path,
                                                                            monkeypatch):
    text = " ".join((ROOT / "docs" / "recording.md").read_text().split())
    period = float(re.search(r"at most once every (\d+(?:\.\d+)?) s of wall time", text)[1])
    assert recorder.METADATA_PERIOD == period
    clock = Clock()
    monkeypatch.setattr(recorder.time, "monotonic", clock)
    rec = BagRecorder(tmp_path / "bag", {"config": "x"}, chunk_size=4096)
    path = tmp_path / "bag" / "metadata.yaml"

    def count():
        info = yaml.safe_load(path.read_text())["rosbag2_bagfile_information"]
        return info["message_count"]

    def write(n, topic="/a"):
        for _ in range(n):
            rec.write(topic, TYPE, 1.0, PAYLOAD)
    write(3)                          # a new topic: rewritten at the first chunk's end
    first = count()
    assert first > 0
    clock.t += period                 # exactly a period later: not yet
    write(3)
    assert count() == first
    clock.t += 1e-6                   # just over: rewritten at the next chunk's end
    write(3)
    assert count() > first
    now = count()
    write(3, "/b")                    # a new topic: at once, whatever the clock
    assert count() > now
    rec.close()


def test_free_space_is_read_every_check_every_blocks(tmp_path, monkeypatch):
    reads = []
    monkeypatch.setattr(recorder, "free_bytes", lambda p: reads.append(p) or 10 ** 12)
    text = (ROOT / "docs" / "recording.md").read_text()
    every = int(re.search(r"checked every (\d+) blocks", text)[1])
    assert RecordingSink.CHECK_EVERY == every
    rec = BagRecorder(tmp_path / "bag", {"config": "x"})
    sink = RecordingSink(rec, min_free_bytes=1)
    for _ in range(2 * every + 1):
        sink.write(None, [])
    assert len(reads) == 3 and sink.free == 10 ** 12
    sink.close()


def test_an_empty_directory_may_become_a_recording_and_nothing_else_that_exists(tmp_path):
    (tmp_path / "empty").mkdir()
    check_record_path(tmp_path / "empty")                       # allowed
    check_record_path(tmp_path / "new")                         # allowed
    (tmp_path / "file").write_text("x")
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "a").write_text("x")
    for name in ("file", "full"):
        with pytest.raises(RecorderError, match="it exists and is not an empty directory") as e:
            check_record_path(tmp_path / name)
        assert e.value.errno == errno.EEXIST
    BagRecorder(tmp_path / "empty", {"config": "x"}).close()   # and records there
    assert (tmp_path / "empty" / "metadata.yaml").exists()


def test_a_failure_while_closing_after_a_write_error_still_reports_the_write_error(
        tmp_path, monkeypatch):
    rec = BagRecorder(tmp_path / "bag", {"config": "x"}, chunk_size=4096)
    stream = rec.current.stream

    def bad_close():
        raise OSError(errno.EIO, "close failed")
    monkeypatch.setattr(stream, "close", bad_close)
    with pytest.raises(RecorderError, match="stopped: disk full; what was written before") as e:
        rec._fail(OSError(errno.ENOSPC, "No space left on device"))
    assert e.value.errno == errno.ENOSPC and rec.closed


def test_the_static_frames_are_stamped_at_time_zero_by_default():
    cfg = paper_config()
    (topic, kind, data), = recorder.static_messages(cfg)
    assert (topic, kind) == ("/tf_static", "tf2_msgs/msg/TFMessage")
    assert data == recorder.static_messages(cfg, 0.0)[0][2] != recorder.static_messages(
        cfg, 1.0)[0][2]


class Msg:
    def __init__(self, topic):
        self.topic, self.type, self.time, self.cdr = topic, TYPE, 1.0, PAYLOAD


def test_a_skipped_topic_leaves_the_others_of_its_block(tmp_path):
    rec = BagRecorder(tmp_path / "bag", {"config": "x"})
    sink = RecordingSink(rec, node="/rig/bearing_sim", skip={"/rig/bearing_sim/a"})
    sink.write(None, [Msg("a"), Msg("b"), Msg("/c"), Msg("a")])
    assert rec.counts == {"/rig/bearing_sim/b": 1, "/c": 1}
    sink.close()


def test_no_free_space_floor_unless_asked(tmp_path, monkeypatch):
    monkeypatch.setattr(recorder, "free_bytes", lambda p: 0)
    rec = BagRecorder(tmp_path / "bag", {"config": "x"})
    sink = RecordingSink(rec)
    sink.write(None, [Msg("a")])                    # a full disk, but no floor: written
    assert sink.free == 0 and rec.counts == {"/bearing_sim/a": 1}
    with pytest.raises(RecorderError, match="0.0 MB free on its disk, below "
                                            r"record_min_free_bytes = 1 \(0.0 MB\)"):
        RecordingSink(rec, min_free_bytes=1).write(None, [Msg("a")])
    sink.close()


def test_a_closed_recording_stays_closed(tmp_path):
    rec = BagRecorder(tmp_path / "bag", {"config": "x"})
    rec.write("/a", TYPE, 1.0, PAYLOAD)
    rec.close()
    rec.close()                                     # a second close does nothing
    assert rec.closed
    with pytest.raises(RecorderError, match="is closed") as e:
        rec.write("/a", TYPE, 2.0, PAYLOAD)
    assert e.value.errno == errno.EBADF
    info = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())
    assert info["rosbag2_bagfile_information"]["message_count"] == 1


def test_a_recording_without_messages_lasts_zero(tmp_path):
    rec = BagRecorder(tmp_path / "bag", {"config": "x"})
    rec.close()
    info = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())[
        "rosbag2_bagfile_information"]
    assert info["duration"] == {"nanoseconds": 0} and info["message_count"] == 0
    assert info["starting_time"] == {"nanoseconds_since_epoch": 0}
    (f,) = info["files"]
    assert f["duration"] == {"nanoseconds": 0} and f["message_count"] == 0
    assert f["starting_time"] == {"nanoseconds_since_epoch": 0}


@pytest.mark.parametrize("free, floor, text", [
    (1_049_999, 1_050_001, "1.0 MB free on its disk, below record_min_free_bytes = 1050001 "
                           "(1.1 MB)"),
    (1_050_001, 2_049_999, "1.1 MB free on its disk, below record_min_free_bytes = 2049999 "
                           "(2.0 MB)")])
def test_the_floor_message_gives_both_figures_in_mb(tmp_path, monkeypatch, free, floor, text):
    monkeypatch.setattr(recorder, "free_bytes", lambda p: free)
    rec = BagRecorder(tmp_path / "bag", {"config": "x"})
    with pytest.raises(RecorderError) as e:
        RecordingSink(rec, min_free_bytes=floor).check_space()
    assert str(e.value).endswith("stopped: " + text)
    rec.close()


def test_a_write_error_without_a_description_is_named_by_its_text(tmp_path):
    rec = BagRecorder(tmp_path / "bag", {"config": "x"})
    with pytest.raises(RecorderError, match="stopped: controller on fire; what was written"):
        rec._fail(OSError("controller on fire"))


def test_runtime_paths_stay_under_the_record_root(tmp_path):
    root = tmp_path / "root"
    (root / "sub").mkdir(parents=True)
    assert path_under_root("sub/bag", root) == (root / "sub" / "bag").resolve()
    assert path_under_root(str(root / "bag"), root) == (root / "bag").resolve()
    assert path_under_root(".", root) == root.resolve()              # the root itself
    for bad in ("../bag", str(tmp_path / "elsewhere"), "sub/../../bag"):
        with pytest.raises(RecorderError, match=r"leaves record_root = ") as e:
            path_under_root(bad, root)
        assert e.value.errno == errno.EPERM
    (root / "out").symlink_to(tmp_path)                              # a link leading out
    with pytest.raises(RecorderError, match="leaves record_root"):
        path_under_root("out/bag", root)
    (root / "link").symlink_to(root / "sub")                         # a link as the target
    with pytest.raises(RecorderError, match="is a symbolic link"):
        path_under_root("link", root)


def test_a_commit_file_closes_its_descriptor_once(tmp_path, monkeypatch):
    closed = []
    real = recorder.os.close
    monkeypatch.setattr(recorder.os, "close", lambda fd: closed.append(fd) or real(fd))
    cf = recorder._CommitFile(tmp_path / "x.mcap")
    fd = cf.fd
    cf.close()
    cf.close()
    assert closed == [fd] and cf.fd == -1


def test_each_commit_puts_the_trailer_just_past_the_data_and_within_one_page(tmp_path,
                                                                            monkeypatch):
    reserved = []
    real = recorder.os.posix_fallocate
    monkeypatch.setattr(recorder.os, "posix_fallocate",
                        lambda fd, at, n: reserved.append((at, n)) or real(fd, at, n))
    cf = recorder._CommitFile(tmp_path / "x.mcap")
    t, page = len(recorder.TRAILER), recorder.PAGE
    cf.write(recorder.MAGIC + b"h" * 40)
    cf.commit()                                     # the first: data, empty pad, trailer
    assert cf.size == cf.committed + 9 + t
    assert reserved == [(0, cf.size)]               # its blocks reserved before it is written
    straddled = fitted = 0
    for k in range(40):
        c = cf.committed
        # The trailer's place for this commit: k cycles through "just fits at the page's
        # end", "one byte over", "well over" and plain sizes.
        room = (page - t, page - t + 1, page - 3, 100 + 37 * k)[k % 4]
        d = (room - (c + 9)) % page + (page if k % 3 == 0 else 0) or page
        cf.write(b"\x01" + bytes(8) + b"z" * (d - 9) if d >= 9 else b"z" * d)
        cf.commit()
        at = c + d + 9                              # where the trailer goes if it fits
        if at % page > page - t:
            at += page - at % page                  # else at the next page
            straddled += 1
        else:
            fitted += 1
        assert cf.size >= at + t and at // page == (at + t - 1) // page
        data = (tmp_path / "x.mcap").read_bytes()
        assert data[at:at + t] == recorder.TRAILER and data.endswith(recorder.MAGIC)
        assert cf.committed == c + d
        # The blocks reserved so far run back to back from 0 to the file's end, and a
        # commit that needs no more asks for none.
        assert sum(n for _, n in reserved) == cf.size == reserved[-1][0] + reserved[-1][1]
        assert all(n > 0 for _, n in reserved)
    assert straddled >= 20 and fitted >= 20
    cf.close()


def test_a_new_recording_file_is_valid_mcap_before_its_first_chunk(tmp_path):
    rec = BagRecorder(tmp_path / "bag", {"config": "x"})
    data = (tmp_path / "bag" / "bag_0.mcap").read_bytes()
    records = list(StreamReader(io.BytesIO(data), skip_magic=False,
                                validate_crcs=True).records)
    assert isinstance(records[-1], Footer) and isinstance(records[-2], DataEnd)
    assert data.endswith(recorder.TRAILER)
    rec.close()


def test_a_write_error_closes_every_open_file(tmp_path):
    rec = BagRecorder(tmp_path / "bag", {"config": "x"}, chunk_size=4096, max_bytes=8192)
    for i in range(20):
        rec.write("/a", TYPE, 1.0 + i * 0.01, PAYLOAD)
    assert len(rec.files) >= 2 and rec.files[0].stream is None
    stream = rec.current.stream
    with pytest.raises(RecorderError):
        rec._fail(OSError(errno.EIO, "Input/output error"))
    assert stream.fd == -1


def test_a_missing_parent_is_named(tmp_path):
    for target in (check_record_path, lambda p: BagRecorder(p, {"config": "x"})):
        with pytest.raises(RecorderError, match="parent directory .*missing.* does not "
                                                "exist") as e:
            target(tmp_path / "missing" / "bag")
        assert e.value.errno == errno.ENOENT


def test_a_directory_that_refuses_the_probe_is_named_with_the_reason(tmp_path, monkeypatch):
    def refuse(self, data):
        raise OSError("probe refused")
    monkeypatch.setattr(Path, "write_bytes", refuse)
    with pytest.raises(RecorderError, match=r"cannot record to .*bag': probe refused$"):
        BagRecorder(tmp_path / "bag", {"config": "x"})


def test_recording_metadata_takes_keywords():
    with pytest.raises(TypeError):
        recorder.recording_metadata(paper_config(), "cli", "/bearing_sim")
    meta = recorder.recording_metadata(paper_config(), source="cli", node="/bearing_sim")
    assert meta["source"] == "cli" and meta["start_sample"] == "0"


def test_file_durations_count_from_the_first_message_even_at_log_time_zero(tmp_path):
    for first in (0.0, 1.0):
        rec = BagRecorder(tmp_path / f"bag{first:g}", {"config": "x"})
        for t in (first, first + 0.25, first + 0.5):
            rec.write("/a", TYPE, t, PAYLOAD)
        rec.close()
        info = yaml.safe_load((tmp_path / f"bag{first:g}" / "metadata.yaml").read_text())[
            "rosbag2_bagfile_information"]
        (f,) = info["files"]
        assert f["duration"] == {"nanoseconds": 500_000_000} == info["duration"]
        assert f["starting_time"] == {"nanoseconds_since_epoch": int(first * 1e9)}


def test_a_file_is_split_off_once_it_spans_max_duration_exactly(tmp_path):
    # Chunks of one message each, so the rotation rule is looked at after every message.
    rec = BagRecorder(tmp_path / "bag", {"config": "x"}, chunk_size=1024, max_duration=1.0)
    for t in (1.0, 1.5, 2.0, 2.5, 3.0):
        rec.write("/a", TYPE, t, PAYLOAD)
    rec.close()
    assert [f.count for f in rec.files] == [3, 2]
    assert (rec.files[0].start, rec.files[0].end) == (1_000_000_000, 2_000_000_000)
    # One nanosecond short of the span: no split. And by default, never.
    for name, kw, counts in (("short", {"max_duration": 1.0}, [2]), ("default", {}, [2])):
        rec = BagRecorder(tmp_path / name, {"config": "x"}, chunk_size=1024, **kw)
        for t in (1.0, 1.999999999) if name == "short" else (1.0, 100.0):
            rec.write("/a", TYPE, t, PAYLOAD)
        rec.close()
        assert [f.count for f in rec.files] == counts


def test_the_recorder_s_options_are_keywords(tmp_path):
    with pytest.raises(TypeError):
        BagRecorder(tmp_path / "bag", {"config": "x"}, 4096)


def test_free_space_is_minus_one_until_first_read(tmp_path):
    rec = BagRecorder(tmp_path / "bag", {"config": "x"})
    sink = RecordingSink(rec)
    assert sink.free == -1                 # /diagnostics' record_free_bytes: not read yet
    sink.write(None, [])
    assert sink.free > 0
    sink.close()


def test_a_metadata_yaml_that_cannot_be_written_leaves_the_last_one_and_no_temporary(
        tmp_path, monkeypatch):
    rec = BagRecorder(tmp_path / "bag", {"config": "x"})
    path = tmp_path / "bag" / "metadata.yaml"
    before = path.read_text()
    real = Path.write_text

    def full(self, text, *a, **k):
        real(self, text[:10], *a, **k)            # a part written, then the disk is full
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(Path, "write_text", full)
    rec.write("/a", TYPE, 1.0, PAYLOAD)
    rec._write_metadata_yaml("recording")         # does not raise
    assert path.read_text() == before
    assert not (tmp_path / "bag" / ".metadata.yaml.tmp").exists()
    monkeypatch.setattr(Path, "write_text", real)
    rec.close()
    info = yaml.safe_load(path.read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == 1 and info["custom_data"]["bearing_sim.state"] == "complete"


def test_a_read_only_parent_is_refused(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=1m", "tmpfs", str(ro)],
                      capture_output=True).returncode:
        pytest.skip("cannot mount a read-only tmpfs here (needs root)")
    try:
        with pytest.raises(RecorderError, match="parent directory .* is not writable") as e:
            check_record_path(ro / "bag")
        assert e.value.errno == errno.EACCES
    finally:
        subprocess.run(["umount", "-l", str(ro)])


def test_close_closes_any_descriptor_even_zero(monkeypatch):
    closed = []
    monkeypatch.setattr(recorder.os, "close", closed.append)
    cf = recorder._CommitFile.__new__(recorder._CommitFile)
    cf.fd = 0                                  # a daemon without stdin can be handed fd 0
    cf.close()
    assert closed == [0] and cf.fd == -1


def test_recording_files_are_created_rw_r__r__(tmp_path):
    old = os.umask(0)
    try:
        rec = BagRecorder(tmp_path / "bag", {"config": "x"})
    finally:
        os.umask(old)
    assert (tmp_path / "bag" / "bag_0.mcap").stat().st_mode & 0o777 == 0o644
    rec.close()


def test_free_space_is_read_from_the_nearest_existing_directory(tmp_path):
    deep = tmp_path / "a" / "b" / "c"
    assert abs(recorder.free_bytes(deep) - recorder.free_bytes(tmp_path)) < 64 << 20


def test_a_probe_error_without_errno_is_eacces(tmp_path, monkeypatch):
    def refuse(self, data):
        raise OSError("probe refused")
    monkeypatch.setattr(Path, "write_bytes", refuse)
    with pytest.raises(RecorderError) as e:
        BagRecorder(tmp_path / "bag", {"config": "x"})
    assert e.value.errno == errno.EACCES


def test_every_file_carries_the_events_so_far(tmp_path):
    rec = BagRecorder(tmp_path / "bag", {"config": "x"}, chunk_size=1024, max_bytes=6000)
    rec.add_event({"kind": "speed", "value": 100.0})
    for i in range(6):
        rec.write("/a", TYPE, 1.0 + i * 0.1, PAYLOAD)
    rec.close()
    assert len(rec.files) >= 2
    for f in rec.files:
        with open(tmp_path / "bag" / f.name, "rb") as fh:
            events = [m.metadata for m in make_reader(fh).iter_metadata()
                      if m.name == "bearing_sim.event"]
        assert events == [{"kind": "speed", "value": "100.0"}]


def test_the_default_chunk_is_the_config_s(tmp_path):
    rec = BagRecorder(tmp_path / "bag", {"config": "x"})
    assert rec.chunk_size == Config().rig.record_chunk_size == 1 << 20
    rec.close()


def test_a_file_that_cannot_be_created_is_named(tmp_path):
    rec = BagRecorder(tmp_path / "bag", {"config": "x"}, chunk_size=1024, max_bytes=3000)
    (tmp_path / "bag" / "bag_1.mcap").write_bytes(b"in the way")
    with pytest.raises(RecorderError, match=r"cannot create '.*/bag/bag_1\.mcap': File exists"):
        for i in range(10):
            rec.write("/a", TYPE, 1.0 + i * 0.1, PAYLOAD)


def test_trailers_keep_to_the_pages_a_write_is_cut_at():
    assert recorder.PAGE == 4096 and mmap.PAGESIZE % recorder.PAGE == 0


def test_the_first_and_the_final_commit_write_in_one_go(tmp_path, monkeypatch):
    writes = []
    real = recorder.os.pwrite
    monkeypatch.setattr(recorder.os, "pwrite", lambda fd, b, at: writes.append(at) or real(
        fd, b, at))
    cf = recorder._CommitFile(tmp_path / "x.mcap")
    cf.write(recorder.MAGIC + b"h" * (recorder.PAGE - 30))    # its trailer would straddle
    cf.commit()
    assert writes == [0]
    cf.write(b"\x01" + bytes(8) + b"z" * 100)
    cf.commit()
    assert len(writes) == 1 + 5
    writes.clear()
    cf.write(b"summary" + recorder.MAGIC)
    cf.commit(final=True)
    assert len(writes) == 1 and cf.size == cf.committed
    cf.close()


@pytest.mark.parametrize("code, kept", [(errno.EOPNOTSUPP, True), (errno.EINVAL, True),
                                        (errno.ENOSPC, False), (errno.EIO, False)])
def test_only_a_file_system_without_fallocate_is_excused(tmp_path, monkeypatch, code, kept):
    def refuse(fd, at, n):
        raise OSError(code, os.strerror(code))
    monkeypatch.setattr(recorder.os, "posix_fallocate", refuse)
    cf = recorder._CommitFile(tmp_path / "x.mcap")
    cf.write(recorder.MAGIC)
    if kept:
        cf.commit()
        assert cf.committed == len(recorder.MAGIC)
    else:
        with pytest.raises(OSError) as e:
            cf.commit()
        assert e.value.errno == code and cf.committed == 0
    cf.close()


def test_the_padding_opcode_is_a_private_one():
    assert 0x80 <= recorder.PAD_OPCODE <= 0xFF          # the MCAP spec's private range
    assert recorder._pad(5) == bytes([recorder.PAD_OPCODE]) + (5).to_bytes(8, "little")


def test_a_recorder_error_reads_as_its_message_alone():
    assert str(RecorderError(errno.ENOENT, "cannot record to 'x'")) == "cannot record to 'x'"
    assert str(RecorderError("no errno here")) == "no errno here"


def test_a_file_is_split_off_once_it_holds_max_bytes_exactly(tmp_path):
    def record(name, max_bytes):
        rec = BagRecorder(tmp_path / name, {"config": "x"}, chunk_size=1024,
                          max_bytes=max_bytes)
        sizes = []                            # the first file's bytes after each message
        for i in range(4):
            rec.write("/a", TYPE, 1.0 + i * 0.1, PAYLOAD)
            sizes.append(rec.current.stream.committed)
        rec.close()
        return rec, sizes
    _, sizes = record("probe", 0)             # never split: one file throughout
    rec, _ = record("bag", sizes[1])          # exactly the size after the second chunk
    assert [f.count for f in rec.files] == [2, 2, 0]     # the second file fills alike
    rec, _ = record("over", sizes[1] + 1)
    assert [f.count for f in rec.files] == [3, 1]


def test_a_file_that_cannot_be_created_without_errno_is_eio(tmp_path, monkeypatch):
    rec = BagRecorder(tmp_path / "bag", {"config": "x"})

    def refuse(path):
        raise OSError("no such luck")
    monkeypatch.setattr(recorder, "_CommitFile", refuse)
    with pytest.raises(RecorderError, match="cannot create .*: no such luck") as e:
        rec._open_file()
    assert e.value.errno == errno.EIO


def test_a_full_disk_at_close_is_reported_and_the_recording_closed(tmp_path, monkeypatch):
    rec = BagRecorder(tmp_path / "bag", {"config": "x"})
    rec.write("/a", TYPE, 1.0, PAYLOAD)

    def full(final=False):
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(rec.current.stream, "commit", full)
    with pytest.raises(RecorderError, match="stopped: disk full; what was written before "
                                            r"\(up to 1 messages\) stays readable"):
        rec.close()
    assert rec.closed
