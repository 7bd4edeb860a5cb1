"""rosbag2-compatible MCAP recording that survives being killed.

A recording is a rosbag2 directory (``metadata.yaml`` version 9,
``storage_identifier: mcap``) around one or more ``.mcap`` files: ``ros2``
profile, ``ros2msg`` schemas, ``cdr`` messages, and a metadata record named
``bearing_sim`` holding the resolved config, the package version and the
seed. Runtime changes (speed commands, parameter sets) are metadata records
named ``bearing_sim.event``, so ``bearing-sim regenerate`` can re-run the
recording bit for bit.

**Crash safety.** The mcap library's Writer formats every record and the
final summary. It writes into :class:`_CommitFile`, which keeps the bytes
in memory. Between chunks the file ends in an empty padding record and a
provisional ``DataEnd`` + ``Footer`` trailer; a complete chunk goes in behind
the padding in a few writes ordered so that a kill cut anywhere (a write is
cut only between pages) leaves a readable file (:meth:`_CommitFile.commit`).
The space is reserved before the data goes in (``posix_fallocate``), so a
full disk fails with the file whole. A process killed at any instant
therefore leaves a valid, unindexed MCAP holding every chunk but the one in
progress. A clean close writes the summary and index, like any MCAP writer. ``metadata.yaml`` is rewritten
atomically as the recording grows.
"""

from __future__ import annotations

import errno
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.data_stream import RecordBuilder
from mcap.records import DataEnd, Footer
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import CompressionType, Writer

from .. import __version__
from .bag_metadata import (file_lines, metadata_text, recording_metadata,  # noqa: F401
                           resolve_topic, static_messages)
from .record_paths import RecorderError, check_record_path, path_under_root  # noqa: F401
from .ros_types import SCHEMAS, TYPE_HASHES, qos_yaml

__all__ = ["BagRecorder", "RecorderError", "RecordingSink", "COMPRESSIONS", "check_record_path",
           "path_under_root", "free_bytes",
           "recording_metadata", "resolve_topic", "static_messages"]

MAGIC = b"\x89MCAP0\r\n"
COMPRESSIONS = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                "none": CompressionType.NONE}
METADATA_PERIOD = 1.0   # s of wall time between metadata.yaml refreshes
#: libyaml's safe dumper where PyYAML has it (about 4x faster: metadata.yaml is written
#: every second while recording), else the pure-Python one; both write the same text.
SAFE_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


def _trailer() -> bytes:
    b = RecordBuilder()
    DataEnd(data_section_crc=0).write(b)
    Footer(summary_start=0, summary_offset_start=0, summary_crc=0).write(b)
    return b.end() + MAGIC


TRAILER = _trailer()

#: A record of a private opcode (0x80..0xFF are the spec's own): every MCAP reader
#: skips a record it does not know by its length. See _CommitFile.commit.
PAD_OPCODE = 0x80
PAGE = 4096         # a fatal signal cuts a write short only between two pages


def _pad(length: int) -> bytes:
    """The 9-byte header of a padding record whose ``length`` bytes follow it."""
    return bytes([PAD_OPCODE]) + length.to_bytes(8, "little")


def _pwrite_all(fd: int, view: memoryview, offset: int) -> None:
    """pwrite all of ``view`` at ``offset`` (a short write goes on from where it stopped)."""
    while view:
        n = os.pwrite(fd, view, offset)
        view = view[n:]
        offset += n


class _CommitFile:
    """Write target for ``mcap.writer.Writer`` that commits whole chunks atomically."""

    def __init__(self, path: Path):
        self.path = path
        self.fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        self.committed = 0      # bytes of real content on disk
        self.size = 0           # file size (content + trailer)
        self.pending = bytearray()

    def write(self, data) -> int:
        self.pending += data
        return len(data)

    def tell(self) -> int:
        return self.committed + len(self.pending)

    def flush(self) -> None:
        pass

    def commit(self, final: bool = False) -> None:
        """Write pending bytes; the file then ends in a provisional trailer unless ``final``.

        A reader must find a whole recording at every instant, even when the process
        is killed mid-commit: a SIGKILL can cut a pwrite short at any page. Readers
        look for the footer at the end of the file, and some (rosbags) then scan
        every record up to it. So between commits the file is ``[content][pad]
        [trailer]``, ``pad`` an empty padding record, and a commit of ``d`` bytes
        goes in steps that each leave a readable file, wherever a write is cut:

        1. the trailer at the new end, ``d`` bytes further or up to a page more, so
           that it lies within one page (a hole before it);
        2. the pad header's length set to ``d``: the hole and the old trailer
           become the pad's payload (steps 1 and 2 are 50 and 9-byte writes,
           microseconds apart: the only moment a reader scanning every record would
           fail, against the whole 1 MB write of a chunk before);
        3. the hole reserved (``posix_fallocate``), so a full disk fails here, with
           the file still whole;
        4. the new data after its first 9 bytes, and a pad header after it up to
           the trailer, all inside the pad's payload;
        5. the first 9 bytes over the pad header.

        The first commit and the final one (the summary, at close) write in one go.
        (What remains: a 9-byte header write of steps 2 or 5 that straddles two pages
        could be cut between them, a window of nanoseconds once in 450 commits.)
        """
        if not self.pending and not final:
            return
        c, d = self.committed, len(self.pending)
        if final or c == 0:
            data = memoryview(bytes(self.pending) + (b"" if final else _pad(0) + TRAILER))
            self._reserve(c + len(data))
            _pwrite_all(self.fd, data, c)
            end = c + len(data)
        else:
            data = memoryview(bytes(self.pending))
            t = len(TRAILER)
            at = c + d + 9                     # the new trailer, on one page: a write
            if at % PAGE > PAGE - t:           # within a page is never cut in two
                at += PAGE - at % PAGE
            end = at + t
            _pwrite_all(self.fd, memoryview(TRAILER), at)                    # 1
            _pwrite_all(self.fd, memoryview(_pad(at - c - 9)), c)            # 2
            self._reserve(end)                                               # 3
            _pwrite_all(self.fd, data[9:], c + 9)                            # 4
            _pwrite_all(self.fd, memoryview(_pad(at - c - d - 9)), c + d)
            _pwrite_all(self.fd, data[:9], c)                                # 5
        self.committed += d
        self.pending.clear()
        self.size = max(self.size, end)
        if final:
            os.ftruncate(self.fd, self.committed)
            self.size = self.committed

    def _reserve(self, end: int) -> None:
        """Allocate the file's blocks up to ``end`` (ENOSPC now rather than mid-write)."""
        if end > self.size:
            try:
                os.posix_fallocate(self.fd, self.size, end - self.size)
            except OSError as exc:
                if exc.errno not in (errno.EOPNOTSUPP, errno.EINVAL):
                    raise

    def close(self) -> None:
        """Close the file once; later calls do nothing (the fd number may be reused)."""
        fd, self.fd = self.fd, -1
        if fd >= 0:
            os.close(fd)


@dataclass
class _File:
    name: str
    stream: _CommitFile | None                     # None once finished
    writer: Writer | None                          # None once finished
    channels: dict = field(default_factory=dict)   # topic -> channel id
    schemas: dict = field(default_factory=dict)    # type -> schema id
    start: int | None = None                       # first log time (ns)
    end: int = 0
    count: int = 0


def free_bytes(path) -> int:
    """Bytes free for an unprivileged writer on the file system holding ``path``."""
    p = Path(path)
    while not p.exists() and p != p.parent:
        p = p.parent
    st = os.statvfs(p)
    return st.f_bavail * st.f_frsize


class BagRecorder:
    """Writes one rosbag2 directory.

    Args:
        path: the bag directory; it must not exist yet (or be empty), and its
            parent must be a writable directory.
        metadata: the ``bearing_sim`` metadata record (str -> str).
        chunk_size: uncompressed bytes per MCAP chunk: at most this much is
            lost if the process is killed.
        compression: ``none`` (default), ``zstd`` or ``lz4``, per chunk.
        max_bytes: start a new file after this many bytes (0 = never).
        max_duration: start a new file after this span of log time in s (0 = never).
        qos_depth: the publishers' history depth, for ``offered_qos_profiles``.
        static: ``(topic, type, cdr bytes)`` written at the head of every file, at
            the log time of its first message: the ``/tf_static`` frames, so a
            viewer places them whichever file it opens (see ``static_messages``).

    Raises:
        RecorderError: the directory cannot be created or is not empty.
    """

    def __init__(self, path, metadata: dict, *, chunk_size: int = 1 << 20,
                 compression: str = "none", max_bytes: int = 0, max_duration: float = 0.0,
                 qos_depth: int = 10, static=()):
        self.path = Path(path)
        self.static = [(str(t), str(k), bytes(d)) for t, k, d in static]
        if compression not in COMPRESSIONS:
            raise ValueError(f"record compression {compression!r}: one of "
                             f"{', '.join(COMPRESSIONS)}")
        self.metadata = {k: str(v) for k, v in metadata.items()}
        self.chunk_size = int(chunk_size)
        self.compression = compression
        self.max_bytes = int(max_bytes)
        self.max_duration_ns = int(max_duration * 1e9)
        self.qos_depth = qos_depth
        self.events: list[dict] = []
        self.files: list[_File] = []
        self.topics: dict[str, str] = {}       # topic -> type, in first-seen order
        self.counts: dict[str, int] = {}
        self.closed = False
        self._yaml_written = 0.0
        self._new_topics = False
        # metadata.yaml's entries for the finished files, dumped once each when the file
        # ends (its names list and its files list): a refresh re-dumps only the open
        # file, so its cost stays flat however many files a long recording splits into.
        self._finished_names = ""
        self._finished_entries = ""
        self._prepare_dir()
        self._open_file()
        self._write_metadata_yaml("recording")

    # -- set-up -------------------------------------------------------------------------

    def _prepare_dir(self) -> None:
        p = self.path
        parent = p.parent if str(p.parent) else Path(".")
        if p.exists():
            if not p.is_dir():
                raise RecorderError(errno.EEXIST, f"cannot record to {str(p)!r}: a file of that "
                                    "name exists")
            if any(p.iterdir()):
                raise RecorderError(errno.EEXIST, f"cannot record to {str(p)!r}: the directory "
                                    "exists and is not empty (recordings are never overwritten)")
        elif not parent.is_dir():
            raise RecorderError(errno.ENOENT, f"cannot record to {str(p)!r}: parent directory "
                                f"{str(parent)!r} does not exist")
        try:
            p.mkdir(exist_ok=True)
            probe = p / ".write_test"
            probe.write_bytes(b"")
            probe.unlink()
        except OSError as exc:
            raise RecorderError(exc.errno or errno.EACCES,
                                f"cannot record to {str(p)!r}: {exc.strerror or exc}") from None

    def _open_file(self) -> None:
        name = f"{self.path.name}_{len(self.files)}.mcap"
        try:
            stream = _CommitFile(self.path / name)
        except OSError as exc:
            raise RecorderError(exc.errno or errno.EIO, f"cannot create "
                                f"{str(self.path / name)!r}: {exc.strerror or exc}") from None
        # The data CRC covers what lies between the chunks too (the config and the events).
        writer = Writer(stream, chunk_size=self.chunk_size,
                        compression=COMPRESSIONS[self.compression], enable_data_crcs=True)
        writer.start(profile="ros2", library=f"bearing_sim_ros {__version__}")
        f = _File(name, stream, writer)
        self.files.append(f)
        writer.add_metadata("bearing_sim", dict(self.metadata, file_index=str(len(self.files) - 1)))
        for event in self.events:           # every file can be regenerated on its own
            writer.add_metadata("bearing_sim.event", event)
        self._commit(f)

    # -- writing ------------------------------------------------------------------------

    @property
    def current(self) -> _File:
        return self.files[-1]

    def _channel(self, f: _File, topic: str, type_name: str) -> int:
        cid = f.channels.get(topic)
        if cid is None:
            sid = f.schemas.get(type_name)
            if sid is None:
                sid = f.writer.register_schema(type_name, SchemaEncoding.ROS2,
                                               SCHEMAS[type_name].encode())
                f.schemas[type_name] = sid
            cid = f.writer.register_channel(topic, MessageEncoding.CDR, sid, {
                "offered_qos_profiles": qos_yaml(topic), "topic_type_hash": TYPE_HASHES[type_name]})
            f.channels[topic] = cid
        if topic not in self.topics:
            self.topics[topic] = type_name
            self.counts[topic] = 0
            self._new_topics = True     # readers list topics from metadata.yaml
        return cid

    def write(self, topic: str, type_name: str, log_time: float, data: bytes) -> None:
        """Add one serialized message; ``log_time`` is simulation time (s).

        Raises:
            RecorderError: writing failed (e.g. disk full). Everything committed
                before stays readable; the recorder is closed.
        """
        if self.closed:
            raise RecorderError(errno.EBADF, f"recording {str(self.path)!r} is closed")
        f = self.current
        ns = int(round(log_time * 1e9))
        if f.count == 0 and self.static:
            for s_topic, s_type, s_data in self.static:
                self._add(f, s_topic, s_type, ns, s_data)
        self._add(f, topic, type_name, ns, data)
        if f.stream.pending:               # the writer just finished a chunk
            self._commit(f)
            if self._rotation_due(f):
                self._rotate()

    def _add(self, f: _File, topic: str, type_name: str, ns: int, data: bytes) -> None:
        cid = self._channel(f, topic, type_name)
        f.writer.add_message(cid, log_time=ns, data=data, publish_time=ns,
                             sequence=self.counts[topic])
        if f.start is None:
            f.start = ns
        f.end = max(f.end, ns)
        f.count += 1
        self.counts[topic] += 1

    def add_event(self, event: dict) -> None:
        """Record a runtime change (kept for every later file too)."""
        event = {k: str(v) for k, v in event.items()}
        self.events.append(event)
        f = self.current
        f.writer.add_metadata("bearing_sim.event", event)
        self._commit(f)

    def _rotation_due(self, f: _File) -> bool:
        if self.max_bytes and f.stream.committed >= self.max_bytes:
            return True
        return bool(self.max_duration_ns and f.start is not None
                    and f.end - f.start >= self.max_duration_ns)

    def _rotate(self) -> None:
        self._finish(self.current)
        self._open_file()
        self._write_metadata_yaml("recording")

    def _commit(self, f: _File) -> None:
        try:
            f.stream.commit()
        except OSError as exc:
            self._fail(exc)
        if self._new_topics or time.monotonic() - self._yaml_written > METADATA_PERIOD:
            self._new_topics = False
            self._write_metadata_yaml("recording")

    def _fail(self, exc: OSError):
        self.closed = True
        for f in self.files:
            try:
                if f.stream is not None:
                    f.stream.close()
            except OSError:
                pass
        kept = sum(f.count for f in self.files)
        what = "disk full" if exc.errno == errno.ENOSPC else (exc.strerror or str(exc))
        raise RecorderError(exc.errno or errno.EIO,
                            f"recording to {str(self.path)!r} stopped: {what}; what was "
                            f"written before (up to {kept} messages) stays readable") from None

    def _finish(self, f: _File) -> None:
        try:
            f.writer.finish()
            f.stream.commit(final=True)
        except OSError as exc:
            self._fail(exc)
        f.stream.close()
        # The writer holds an index entry for every chunk of the file (about 1 kB each),
        # and the stream's emptied buffer still holds a page of memory (glibc shrinks a
        # mapped block to one page, not to nothing): a finished file keeps only its
        # name, times and count, so a recording split into files holds a bounded amount
        # of memory however long it runs.
        f.writer = None
        f.stream = None
        f.channels = {}
        f.schemas = {}
        names, entries = file_lines(f)
        self._finished_names += names
        self._finished_entries += entries

    def close(self) -> None:
        """Finalise: index and summary in the last file, metadata.yaml complete."""
        if self.closed:
            return
        self._finish(self.current)
        self.closed = True
        self._write_metadata_yaml("complete")
    def _write_metadata_yaml(self, state: str) -> None:
        self._yaml_written = time.monotonic()
        text = metadata_text(self, state)
        tmp = self.path / ".metadata.yaml.tmp"
        try:
            tmp.write_text(text)
            os.replace(tmp, self.path / "metadata.yaml")
        except OSError:
            # A full disk must not take the recording with it: the previous
            # metadata.yaml stays, and the MCAP files are authoritative.
            if tmp.exists():
                tmp.unlink()


class RecordingSink:
    """Feeds a rig's messages and events into a :class:`BagRecorder`.

    Args:
        recorder: an open BagRecorder.
        node: fully qualified node name, to resolve private topics.
        skip: absolute topic names not to record.
    """

    #: Blocks between free-space checks (0.5 s at the default 50 blocks/s).
    CHECK_EVERY = 25

    def __init__(self, recorder: BagRecorder, node: str = "/bearing_sim", skip=(),
                 min_free_bytes: int = 0):
        self.recorder = recorder
        self.node = node
        self.skip = set(skip)
        self.min_free_bytes = int(min_free_bytes)
        self.free = -1                      # bytes free at the last check (-1: not checked)
        self._blocks = 0
        self._names: dict[str, str] = {}

    def check_space(self) -> None:
        """Raise RecorderError (ENOSPC) when the disk has less than ``min_free_bytes`` free."""
        self.free = free_bytes(self.recorder.path)
        if self.min_free_bytes and self.free < self.min_free_bytes:
            raise RecorderError(errno.ENOSPC, f"recording {str(self.recorder.path)!r} stopped: "
                                f"{self.free / 1e6:.1f} MB free on its disk, below "
                                f"record_min_free_bytes = {self.min_free_bytes} "
                                f"({self.min_free_bytes / 1e6:.1f} MB)")

    def write(self, block, messages) -> None:
        if self._blocks % self.CHECK_EVERY == 0:
            self.check_space()
        self._blocks += 1
        for m in messages:
            name = self._names.get(m.topic)
            if name is None:
                name = self._names[m.topic] = resolve_topic(m.topic, self.node)
            if name in self.skip:
                continue
            self.recorder.write(name, m.type, m.time, m.cdr)

    def on_event(self, event: dict) -> None:
        self.recorder.add_event(event)

    def close(self) -> None:
        self.recorder.close()
