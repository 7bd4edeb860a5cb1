"""The block-by-block NPZ writer: a valid zip, exact contents, nothing partial."""

import errno
import hashlib
import io
import os
import stat
import struct
import subprocess
import sys
import zipfile
import zlib

import numpy as np
import pytest

from bearing_sim_ros.datasets import writers
from bearing_sim_ros.datasets.writers import ChannelSpool, NpzWriter, write_mat
from bearing_sim_ros.rig.session import CHANNEL_COLUMNS, Session

from conftest import ROOT, paper_config


def child_env() -> dict:
    return dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]))


def write_run(path, blocks, columns):
    n = sum(b.n for b in blocks)
    w = NpzWriter(path, n, columns)
    for b in blocks:
        w.append({**b.channels, "t": b.t})
    w.finish({"config": np.array("cfg: 1"), "version": np.array("x")})


def test_a_run_written_in_place_equals_the_session_and_savez(tmp_path):
    session = Session(paper_config(sensor__noise_stddev=0.1))
    blocks = [session.advance() for _ in range(7)]
    write_run(tmp_path / "a.npz", blocks, CHANNEL_COLUMNS)
    with np.load(tmp_path / "a.npz") as z:
        assert set(z.files) == set(CHANNEL_COLUMNS) | {"config", "version"}
        for name in CHANNEL_COLUMNS:
            want = np.concatenate([b.t if name == "t" else b.channels[name] for b in blocks])
            assert z[name].dtype == np.float64 and np.array_equal(z[name], want), name
        assert str(z["config"]) == "cfg: 1"
    with zipfile.ZipFile(tmp_path / "a.npz") as zf:
        assert zf.testzip() is None                  # every CRC checks out
        assert all(i.compress_type == zipfile.ZIP_STORED for i in zf.infolist())
    # The same arrays through numpy.savez read back the same.
    np.savez(tmp_path / "b.npz", **{k: np.load(tmp_path / "a.npz")[k] for k in CHANNEL_COLUMNS})
    with np.load(tmp_path / "a.npz") as a, np.load(tmp_path / "b.npz") as b:
        assert all(np.array_equal(a[k], b[k]) for k in CHANNEL_COLUMNS)
    res = subprocess.run(["unzip", "-tq", str(tmp_path / "a.npz")], capture_output=True,
                         text=True)
    if res.returncode != 127:                         # unzip may not be installed
        assert res.returncode == 0, res.stdout + res.stderr
    # Equal data, equal bytes (fixed dates).
    write_run(tmp_path / "c.npz", blocks, CHANNEL_COLUMNS)
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "c.npz").read_bytes()


def test_the_digest_is_the_sha256_of_the_file_as_renamed_into_place(tmp_path):
    session = Session(paper_config(sensor__noise_stddev=0.1))
    blocks = [session.advance() for _ in range(3)]
    w = NpzWriter(tmp_path / "a.npz", sum(b.n for b in blocks), CHANNEL_COLUMNS)
    assert w.sha256 == ""
    for b in blocks:
        w.append({**b.channels, "t": b.t})
    w.finish({"config": np.array("cfg: 1" * 20000), "version": np.array("x")})
    assert w.sha256 == hashlib.sha256((tmp_path / "a.npz").read_bytes()).hexdigest()
    assert (tmp_path / "a.npz").stat().st_size > 1 << 20      # read back in several chunks


def _awkward_arrays():
    rng = np.random.default_rng(3)
    arrays = [np.array("cfg: 1"), np.array("é" * 3000), np.array(""), np.zeros(1),
              np.arange(7), np.zeros((3, 4)), np.zeros((3, 4)).T, np.zeros((0,)),
              np.array(3.5), np.array(True), np.array(b"abc"), np.zeros(5, ">f8"),
              np.zeros((2, 3, 4), "c16"), np.arange(10)[::2], np.zeros(70000),
              np.zeros((1,) * 32), np.zeros((2, 2), dtype=[("a", "<f8"), ("b", "<i4")]),
              np.zeros(3, dtype=("<f8", (2,)))]
    arrays += [np.array("".join(map(chr, rng.integers(32, 0x2FFF, rng.integers(0, 9000)))))
               for _ in range(30)]
    arrays += [rng.normal(size=tuple(int(v) for v in rng.integers(0, 5, rng.integers(0, 6))))
               for _ in range(30)]
    return arrays


def test_an_extra_is_written_as_numpy_writes_it(tmp_path):
    """finish() builds an extra's ``.npy`` from a header kept per dtype and shape; it must
    be write_array's own bytes for every kind of array (records, sub-arrays and Fortran
    order go through write_array itself)."""
    for a in _awkward_arrays():
        buf = io.BytesIO()
        np.lib.format.write_array(buf, a, allow_pickle=False)
        assert writers._npy_bytes(a) == buf.getvalue(), (a.dtype, a.shape)
        assert writers._npy_bytes(a) == buf.getvalue()          # from the kept header


def test_a_failed_atomic_write_removes_its_temporary_and_a_good_one_leaves_none(tmp_path):
    def half(p):
        with open(p, "w") as fh:
            fh.write("half")
        raise OSError(errno.ENOSPC, "No space left on device")
    with pytest.raises(OSError, match="No space"):
        writers.write_atomically(tmp_path / "a.txt", half)
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(RuntimeError):             # failed before it made the temporary
        writers.write_atomically(tmp_path / "a.txt", lambda p: (_ for _ in ()).throw(
            RuntimeError("no")))
    writers.write_atomically(tmp_path / "a.txt", lambda p: open(p, "w").write("whole"))
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]
    assert (tmp_path / "a.txt").read_text() == "whole"


def test_a_short_long_or_interrupted_run_leaves_no_file(tmp_path):
    cols = {"t": 0, "x": 2}
    w = NpzWriter(tmp_path / "r.npz", 10, cols)
    w.append({"t": np.zeros(6), "x": np.zeros((6, 2))})
    with pytest.raises(ValueError, match="more than the 10 rows"):
        w.append({"t": np.zeros(6), "x": np.zeros((6, 2))})
    with pytest.raises(ValueError, match="announced"):
        w.finish()
    assert list(tmp_path.iterdir()) == []
    w = NpzWriter(tmp_path / "r.npz", 10, cols)
    w.append({"t": np.zeros(4), "x": np.zeros((4, 2))})
    w.discard()                                       # Ctrl-C, an error elsewhere
    assert list(tmp_path.iterdir()) == []


# -- the archive, field by field, against PKWARE's APPNOTE (6.3.x), read without zipfile --

LOCAL = struct.Struct("<IHHHHHIIIHH")
CENTRAL = struct.Struct("<IHHHHHHIIIHHHHHII")
DOS_1980_01_01 = (0 << 9) | (1 << 5) | 1          # years since 1980, month, day


def parse_zip64(data: bytes) -> list[dict]:
    """Every member of a zip64 archive with no comment, each header field checked."""
    end = data[-22:]
    sig, disk, cd_disk, n_disk, n_total, cd_size, cd_offset, comment = struct.unpack(
        "<IHHHHIIH", end)
    assert (sig, disk, cd_disk, comment) == (0x06054B50, 0, 0, 0)
    locator = data[-42:-22]
    sig, z64_disk, z64_offset, disks = struct.unpack("<IIQI", locator)
    assert (sig, z64_disk, disks) == (0x07064B50, 0, 1)
    assert z64_offset == len(data) - 42 - 56           # the zip64 end record right before it
    (sig, rec_size, made_by, needed, disk, cd_disk, n_disk64, n_total64, cd_size64,
     cd_offset64) = struct.unpack("<IQHHIIQQQQ", data[z64_offset:z64_offset + 56])
    assert (sig, rec_size, disk, cd_disk) == (0x06064B50, 56 - 12, 0, 0)
    assert (made_by, needed) == (45, 45)                # 4.5: zip64
    assert n_disk64 == n_total64 and n_disk == n_total == min(n_total64, 0xFFFF)
    assert cd_offset64 + cd_size64 == z64_offset and cd_size == min(cd_size64, 0xFFFFFFFF)
    assert cd_offset == 0xFFFFFFFF                      # "see the zip64 record"
    members, pos = [], cd_offset64
    for _ in range(n_total64):
        (sig, made_by, needed, flags, method, time, date, crc, csize, usize, name_len,
         extra_len, comment_len, disk, internal, external, offset) = CENTRAL.unpack_from(
            data, pos)
        assert (sig, flags, method, time, date) == (0x02014B50, 0, 0, 0, DOS_1980_01_01)
        assert (made_by, needed) == (45 | (3 << 8), 45)   # made on Unix, by 4.5
        assert (csize, usize, offset) == (0xFFFFFFFF,) * 3
        assert (comment_len, disk, internal, external) == (0, 0, 0, 0o644 << 16)
        name = data[pos + 46:pos + 46 + name_len]
        tag, size, usize64, csize64, offset64 = struct.unpack_from(
            "<HHQQQ", data, pos + 46 + name_len)
        assert (extra_len, tag, size) == (28, 1, 24) and usize64 == csize64
        pos += 46 + name_len + extra_len
        # The member's local header says the same.
        (sig, needed_l, flags_l, method_l, time_l, date_l, crc_l, csize_l, usize_l, name_len_l,
         extra_len_l) = LOCAL.unpack_from(data, offset64)
        assert (sig, needed_l, flags_l, method_l, time_l, date_l) == (
            0x04034B50, 45, 0, 0, 0, DOS_1980_01_01)
        assert (crc_l, csize_l, usize_l) == (crc, 0xFFFFFFFF, 0xFFFFFFFF)
        assert data[offset64 + 30:offset64 + 30 + name_len_l] == name
        tag, size, usize_x, csize_x = struct.unpack_from("<HHQQ", data,
                                                         offset64 + 30 + name_len_l)
        assert (extra_len_l, tag, size, usize_x, csize_x) == (20, 1, 16, usize64, usize64)
        start = offset64 + 30 + name_len_l + extra_len_l
        body = data[start:start + usize64]
        assert zlib.crc32(body) == crc
        members.append({"name": name.decode(), "body": body, "offset": offset64})
    assert pos == z64_offset
    return members


def test_every_header_field_is_what_appnote_prescribes(tmp_path):
    session = Session(paper_config())
    blocks = [session.advance() for _ in range(3)]
    write_run(tmp_path / "a.npz", blocks, {"t": 0, "right/accel": 2})
    members = parse_zip64((tmp_path / "a.npz").read_bytes())
    assert [m["name"] for m in members] == ["t.npy", "right/accel.npy", "config.npy",
                                            "version.npy"]
    with np.load(tmp_path / "a.npz") as z:
        for m in members:
            assert np.array_equal(np.load(io.BytesIO(m["body"])), z[m["name"][:-4]])
    with zipfile.ZipFile(tmp_path / "a.npz") as zf:
        assert all(i.date_time == (1980, 1, 1, 0, 0, 0) for i in zf.infolist())


def test_more_than_65535_members_keep_their_count_in_the_zip64_record(tmp_path):
    w = NpzWriter(tmp_path / "many.npz", 1, {})
    w.finish({f"x{i}": np.zeros(1) for i in range(65536)})
    data = (tmp_path / "many.npz").read_bytes()
    assert struct.unpack("<HH", data[-22 + 8:-22 + 12]) == (0xFFFF, 0xFFFF)
    assert len(parse_zip64(data)) == 65536


def test_the_file_is_readable_by_everyone_and_written_by_its_owner(tmp_path):
    old = os.umask(0o022)
    try:
        write_run(tmp_path / "a.npz", [Session(paper_config()).advance()], {"t": 0})
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "a.npz").stat().st_mode) == 0o644


def open_fds() -> set:
    return set(os.listdir("/proc/self/fd"))


def test_a_failure_while_reserving_the_spans_leaves_nothing(tmp_path, monkeypatch):
    from bearing_sim_ros.datasets import writers

    def too_big(fd, length):
        raise OSError(errno.EFBIG, "File too large")
    before = open_fds()
    monkeypatch.setattr(writers.os, "ftruncate", too_big)
    with pytest.raises(OSError, match="too large"):
        NpzWriter(tmp_path / "r.npz", 10, {"t": 0, "x": 2})
    assert list(tmp_path.iterdir()) == [] and open_fds() == before


def test_a_failure_while_writing_the_headers_leaves_nothing(tmp_path, monkeypatch):
    """The members' headers go in at finish(), each in one write with its CRC; a full
    disk there drops the partial file."""
    from bearing_sim_ros.datasets import writers

    w = NpzWriter(tmp_path / "r.npz", 2, {"t": 0, "x": 2})
    w.append({"t": np.zeros(2), "x": np.zeros((2, 2))})
    real, calls = os.pwrite, []

    def full_disk(fd, data, offset):
        calls.append(offset)
        if len(calls) == 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(fd, data, offset)
    before = open_fds()
    monkeypatch.setattr(writers.os, "pwrite", full_disk)
    with pytest.raises(OSError, match="No space"):
        w.finish()
    assert calls[0] == 0 and list(tmp_path.iterdir()) == []
    assert len(open_fds()) == len(before) - 1                 # the writer's own file is shut


def test_a_short_run_is_refused_with_what_was_written_and_announced(tmp_path):
    w = NpzWriter(tmp_path / "r.npz", 10, {"t": 0, "x": 2})
    w.append({"t": np.zeros(7), "x": np.zeros((7, 2))})
    with pytest.raises(ValueError, match=r"^t.npy: 7 values written, 10 announced$"):
        w.finish()
    w = NpzWriter(tmp_path / "r.npz", 10, {"x": 2})
    w.append({"x": np.zeros((3, 2))})
    with pytest.raises(ValueError, match=r"^x.npy: 6 values written, 20 announced$"):
        w.finish()
    assert list(tmp_path.iterdir()) == []


def test_extras_are_never_pickled(tmp_path):
    w = NpzWriter(tmp_path / "r.npz", 1, {"t": 0})
    w.append({"t": np.zeros(1)})
    with pytest.raises(ValueError, match="allow_pickle"):
        w.finish({"config": np.array([{"a": 1}], dtype=object)})
    assert list(tmp_path.iterdir()) == []


def test_discarding_twice_closes_nothing_else(tmp_path):
    before = open_fds()
    w = NpzWriter(tmp_path / "r.npz", 10, {"t": 0})
    w.discard()
    w.discard()
    assert open_fds() == before and list(tmp_path.iterdir()) == []
    w = NpzWriter(tmp_path / "r.npz", 1, {"t": 0})
    w.append({"t": np.zeros(1)})
    w.finish()
    w.discard()                                        # after finish: nothing to drop
    assert open_fds() == before and [p.name for p in tmp_path.iterdir()] == ["r.npz"]


# -- the MAT spool and the MAT file ------------------------------------------------------

def test_a_spool_takes_exactly_the_rows_announced_in_any_blocks(tmp_path):
    spool = ChannelSpool(tmp_path, 5, ["a", "b"])
    spool.append({"a": np.arange(3.0), "b": np.ones((3, 2))})
    spool.append({"a": np.arange(2.0), "b": np.ones((2, 2))})     # 5 of 5: fits
    with pytest.raises(ValueError, match="a: more than the 5 rows announced"):
        spool.append({"a": np.arange(1.0), "b": np.ones((1, 2))})
    spool.finish()
    assert np.array_equal(spool.load("a"), [0, 1, 2, 0, 1]) and spool.load("b").shape == (5, 2)
    wide = ChannelSpool(tmp_path, 3, ["b"])            # 2 columns, 4 rows: too many rows
    with pytest.raises(ValueError, match="b: more than the 3 rows"):
        wide.append({"b": np.ones((4, 2))})
    wide.discard()
    spool.discard()


def test_a_discarded_spool_leaves_no_file_and_no_descriptor(tmp_path):
    before = open_fds()
    spool = ChannelSpool(tmp_path, 4, ["a", "b"])
    spool.append({"a": np.zeros(2), "b": np.zeros(2)})
    assert open_fds() != before
    spool.discard()
    spool.discard()                                    # twice is harmless
    assert open_fds() == before and list(tmp_path.iterdir()) == []


def test_a_mat_file_is_uncompressed_v5_with_the_header_text_in_116_bytes(tmp_path):
    from scipy.io import loadmat, savemat

    de, fe = np.arange(6.0), -np.arange(6.0)
    for header, text in (("short", b"short".ljust(116)),
                         ("x" * 200, b"x" * 116)):
        write_mat(tmp_path / "r.mat", 7, de, fe, 1750.0, header)
        data = (tmp_path / "r.mat").read_bytes()
        assert data[:116] == text
        # The rest is scipy's, byte for byte: the subsystem offset, version 0x0100,
        # little-endian "IM", then the data.
        with open(tmp_path / "plain.mat", "wb") as fh:
            savemat(fh, {"X007_DE_time": de.reshape(-1, 1), "X007_FE_time": fe.reshape(-1, 1),
                         "X007RPM": np.array([[1750.0]])}, format="5", oned_as="column")
        assert data[116:] == (tmp_path / "plain.mat").read_bytes()[116:]
        assert data[124:128] == b"\x00\x01IM"
        # The first data element is a plain matrix (miMATRIX = 14), not miCOMPRESSED (15).
        assert struct.unpack("<I", data[128:132])[0] == 14
        m = loadmat(tmp_path / "r.mat")
        assert m["X007_DE_time"].shape == (6, 1) and np.array_equal(m["X007_DE_time"][:, 0], de)
        assert np.array_equal(m["X007_FE_time"][:, 0], fe) and m["X007RPM"][0, 0] == 1750.0


def test_a_writer_in_a_process_without_stdin_closes_descriptor_0(tmp_path):
    # A daemon or a cluster worker may run with fd 0 closed: the partial file then gets
    # descriptor 0, which discard must close like any other.
    code = (
        "import os, sys\n"
        "from bearing_sim_ros.datasets.writers import NpzWriter\n"
        f"w = NpzWriter({str(tmp_path / 'r.npz')!r}, 4, {{'t': 0}})\n"
        "assert w.fd == 0, w.fd\n"
        "w.discard()\n"
        "try:\n"
        "    os.fstat(0)\n"
        "except OSError:\n"
        "    sys.exit(0)\n"
        "sys.exit('descriptor 0 left open')\n")
    res = subprocess.run([sys.executable, "-c", code], preexec_fn=lambda: os.close(0),
                         capture_output=True, text=True, cwd=ROOT, env=child_env())
    assert res.returncode == 0, res.stdout + res.stderr
    assert list(tmp_path.iterdir()) == []


def test_short_writes_are_carried_on_until_every_byte_is_down(tmp_path, monkeypatch):
    """os.write and os.pwrite may write less than asked (a signal, a full pipe); the
    sidecar's write and finish()'s closing write go on from where each stopped."""
    real_write, real_pwrite = os.write, os.pwrite
    sizes = []
    monkeypatch.setattr(writers.os, "write",
                        lambda fd, data: sizes.append(1) or real_write(fd, bytes(data[:3])))
    monkeypatch.setattr(writers.os, "pwrite", lambda fd, data, offset: sizes.append(2) or
                        real_pwrite(fd, bytes(data[:1000]), offset))
    writers.write_bytes(tmp_path / "a.json", b'{"digest": "abc", "row": {}}')
    assert (tmp_path / "a.json").read_bytes() == b'{"digest": "abc", "row": {}}'
    assert sizes.count(1) == 10
    w = NpzWriter(tmp_path / "r.npz", 4, {"t": 0})
    w.append({"t": np.arange(4.0)})
    w.finish({"config": np.array("x" * 2000)})
    assert sizes.count(2) > 8                       # the 8 kB closing write, 1000 at a time
    with np.load(tmp_path / "r.npz") as z:
        assert np.array_equal(z["t"], np.arange(4.0)) and str(z["config"]) == "x" * 2000
    assert w.sha256 == hashlib.sha256((tmp_path / "r.npz").read_bytes()).hexdigest()
