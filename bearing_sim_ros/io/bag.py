"""Read the rig's recordings back: messages, the embedded config and events.

Reading is sequential and tolerant: a recording whose writer was killed ends
in a provisional trailer instead of a summary. It is read up to its last
complete chunk and reported as cut. A file that is not MCAP, or is damaged
before its first message, gives a :class:`BagError` naming the file.

Bags are untrusted input. Every chunk's CRC is checked (the recorder writes
them); a chunk that fails, or that declares more than ``MAX_CHUNK_BYTES``
uncompressed, or an unknown compression, is reported in :attr:`Bag.damage`
and skipped, and reading goes on with the next one. Damage outside the
chunks is reported too: the data section's CRC (the records between chunks,
such as the config and event metadata), the summary section's CRC (its
indexes and statistics), and a finished recording whose ``metadata.yaml``
declares other message counts than its files hold. No record larger than
``MAX_RECORD_BYTES`` is ever read into memory. ``metadata.yaml`` is checked for
shape before anything in it is used, and only names plain files inside the bag
directory. Whatever the bytes, reading ends in messages, a :class:`BagError`
or a report, never an exception from the parser.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

import zlib

import yaml
from mcap.records import Channel, Chunk, DataEnd, Footer, Message, Metadata, Schema
from mcap.reader import SeekingReader
from mcap.stream_reader import CRCValidationError, StreamReader, breakup_chunk

__all__ = ["Bag", "BagError", "BagMessage", "Pacer", "open_bag", "MAX_CHUNK_BYTES",
           "MAX_RECORD_BYTES"]

#: The recorder's largest chunk (record_chunk_size <= 1 GiB) plus headroom; a chunk
#: declaring more is not ours and is never decompressed.
MAX_CHUNK_BYTES = (1 << 30) + (1 << 20)
MAX_RECORD_BYTES = MAX_CHUNK_BYTES
MAX_METADATA_BYTES = 16 << 20        # a rosbag2 metadata.yaml is a few kB
COMPRESSIONS = ("", "zstd", "lz4")


class BagError(Exception):
    """A recording is missing, unreadable or corrupt (the message names the file)."""


@dataclass(frozen=True)
class BagMessage:
    topic: str
    type: str
    log_time: int     # ns (simulation time for the rig's recordings)
    data: bytes       # CDR


@dataclass
class Bag:
    """A rosbag2 directory (or one bare ``.mcap``) of the rig."""

    path: Path
    files: list[Path]
    yaml_info: dict = field(default_factory=dict)
    #: Set once reading found the end: why the recording is incomplete, or "".
    cut: str = ""
    #: Damage found while reading and skipped over (one line each).
    damage: list = field(default_factory=list)
    metadata: dict = field(default_factory=dict)       # the bearing_sim record
    events: list[dict] = field(default_factory=list)
    _counts: dict = field(default_factory=dict, repr=False)   # topic -> messages read

    @property
    def state(self) -> str:
        """``complete``, ``recording`` (writer still open or killed) or ``unknown``."""
        custom = self.yaml_info.get("custom_data")
        state = custom.get("bearing_sim.state") if isinstance(custom, dict) else None
        return state if isinstance(state, str) else "unknown"

    def time_range(self) -> tuple[int, int] | None:
        """(first, last) log time in ns that a finished recording's metadata.yaml declares.

        None if it declares none, or if the recording never finished (its
        metadata.yaml then lags the data by up to a second).
        """
        if self.state != "complete":
            return None
        try:
            start = int(self.yaml_info["starting_time"]["nanoseconds_since_epoch"])
            span = int(self.yaml_info["duration"]["nanoseconds"])
        except (KeyError, TypeError, ValueError):
            return None
        return (start, start + span) if span >= 0 and start >= 0 else None

    def topics(self) -> dict[str, str]:
        """topic -> type: from metadata.yaml, else the MCAP summary, else the first records."""
        found = {}
        for t in self.yaml_info.get("topics_with_message_count", None) or []:
            try:
                meta = t["topic_metadata"]
                if isinstance(meta["name"], str) and isinstance(meta["type"], str):
                    found[meta["name"]] = meta["type"]
            except (KeyError, TypeError):
                continue
        if found:
            return found
        for path in self.files:
            try:
                with open(path, "rb") as fh:
                    summary = SeekingReader(fh, record_size_limit=MAX_RECORD_BYTES).get_summary()
            except Exception:  # noqa: BLE001 - a damaged summary: read the records instead
                summary = None
            if summary is not None:
                for ch in summary.channels.values():
                    found[ch.topic] = summary.schemas[ch.schema_id].name
                continue
            found.update(self._topics_from_records(path))
        return found

    @staticmethod
    def _topics_from_records(path: Path, most: int = 5000) -> dict[str, str]:
        """topic -> type from the schema and channel records of ``path``, those inside its
        chunks included (the writer puts them in the chunk that first needs them), over
        its first ``most`` top-level records: for a file whose summary is missing or
        damaged. Damage ends the search; what was found stands."""
        schemas: dict[int, str] = {}
        found: dict[str, str] = {}

        def note(rec) -> None:
            if isinstance(rec, Schema):
                schemas[rec.id] = rec.name
            elif isinstance(rec, Channel):
                found[rec.topic] = schemas.get(rec.schema_id, "")

        with open(path, "rb") as fh:
            try:
                for i, rec in enumerate(StreamReader(
                        fh, emit_chunks=True, record_size_limit=MAX_RECORD_BYTES).records):
                    if i >= most:
                        break
                    if not isinstance(rec, Chunk):
                        note(rec)
                    elif (rec.compression in COMPRESSIONS
                          and rec.uncompressed_size <= MAX_CHUNK_BYTES):
                        for inner in breakup_chunk(rec, validate_crc=True):
                            note(inner)
            except Exception:  # noqa: BLE001 - damaged: what was found stands
                pass
        return found

    def messages(self, topics=None) -> Iterator[BagMessage]:
        """Every message in log order within each file, files in order.

        ``self.cut`` tells afterwards whether the recording ended early.
        """
        wanted = set(topics) if topics else None
        self.cut = ""
        self.damage = []
        self.events = []
        self._counts = {}
        for path in self.files:
            yield from self._read_file(path, wanted)
        if not self.cut and self.state == "recording":
            self.cut = ("metadata.yaml says the recording never finished (the recorder was "
                        "killed or is still running)")
        if not self.cut and not self.damage and self.state == "complete":
            self._check_counts()        # (skipped chunks would explain any difference)

    def _check_counts(self) -> None:
        """A finished recording's metadata.yaml must count what its files hold."""
        for t in self.yaml_info.get("topics_with_message_count", None) or []:
            try:
                name, declared = t["topic_metadata"]["name"], t["message_count"]
            except (KeyError, TypeError):
                self.damage.append("metadata.yaml: a topic entry without name or message_count")
                continue
            held = self._counts.get(name, 0)
            if declared != held:
                self.damage.append(f"metadata.yaml declares {declared!r} messages on "
                                   f"{str(name)[:80]!r}; the files hold {held}")
        declared = self.yaml_info.get("message_count")
        held = sum(self._counts.values())
        if declared != held:
            self.damage.append(f"metadata.yaml declares {declared!r} messages in all; the "
                               f"files hold {held}")

    @staticmethod
    def _summary_damage(path: Path, footer: Footer) -> str:
        """Why the summary section of ``path`` fails its CRC ("" = it passes or has none)."""
        if footer.summary_start == 0 or footer.summary_crc == 0:
            return ""
        # The CRC covers the summary records and the footer up to its own crc field.
        end = path.stat().st_size - len(b"\x89MCAP0\r\n") - 4
        if not 0 < footer.summary_start <= end or end - footer.summary_start > MAX_CHUNK_BYTES:
            return f"summary start {footer.summary_start} lies outside the file"
        with open(path, "rb") as fh:
            fh.seek(footer.summary_start)
            crc = zlib.crc32(fh.read(end - footer.summary_start))
        if crc != footer.summary_crc:
            return (f"summary section CRC mismatch ({crc:#010x}, the footer says "
                    f"{footer.summary_crc:#010x}): its indexes and statistics are not to be "
                    "trusted; the messages were read from the data section")
        return ""

    def quick_check(self) -> str:
        """Why the recording looks incomplete, from metadata.yaml and footers alone ("" = fine)."""
        if self.state == "recording":
            return ("metadata.yaml says the recording never finished (the recorder was killed "
                    "or is still running)")
        for path in self.files:
            try:
                with open(path, "rb") as fh:
                    fh.seek(-37, 2)
                    tail = fh.read(37)
            except OSError as exc:
                return f"{path.name}: {exc.strerror or exc}"
            if tail[-8:] != b"\x89MCAP0\r\n" or tail[0] != 0x02:
                return f"{path.name} ends without a footer (truncated)"
            if int.from_bytes(tail[9:17], "little") == 0:
                return f"{path.name} has no index (the recorder was killed)"
        return ""

    def scan(self) -> int:
        """Read through once (metadata, events, cut state); returns the message count."""
        return sum(1 for _ in self.messages())

    def _records(self, path: Path, reader: StreamReader):
        """Records of one file, chunks opened here: a bad chunk is reported and skipped."""
        for rec in reader.records:
            if not isinstance(rec, Chunk):
                yield rec
                continue
            why = ""
            if rec.compression not in COMPRESSIONS:
                why = f"unknown compression {rec.compression[:20]!r}"
            elif rec.uncompressed_size > MAX_CHUNK_BYTES:
                why = (f"declares {rec.uncompressed_size} bytes uncompressed (more than "
                       f"{MAX_CHUNK_BYTES})")
            else:
                try:
                    inner = breakup_chunk(rec, validate_crc=True)
                except CRCValidationError:
                    why = "CRC mismatch"
                except Exception as exc:  # noqa: BLE001 - any parse failure is damage
                    why = f"unreadable ({type(exc).__name__})"
            if why:
                self.damage.append(f"{path.name}: chunk of log times {rec.message_start_time}"
                                   f"..{rec.message_end_time} ns skipped: {why}")
                continue
            yield from inner

    def _read_file(self, path: Path, wanted) -> Iterator[BagMessage]:
        schemas: dict[int, str] = {}
        channels: dict[int, tuple[str, str]] = {}
        count = 0
        finished = False
        try:
            with open(path, "rb") as fh:
                reader = StreamReader(fh, skip_magic=False, emit_chunks=True, validate_crcs=True,
                                      record_size_limit=MAX_RECORD_BYTES)
                for rec in self._records(path, reader):
                    if isinstance(rec, Schema):
                        schemas[rec.id] = rec.name
                    elif isinstance(rec, Channel):
                        channels[rec.id] = (rec.topic, schemas.get(rec.schema_id, ""))
                    elif isinstance(rec, Message):
                        if rec.channel_id not in channels:
                            self.damage.append(f"{path.name}: a message on unknown channel "
                                               f"{rec.channel_id} skipped")
                            continue
                        topic, kind = channels[rec.channel_id]
                        count += 1
                        self._counts[topic] = self._counts.get(topic, 0) + 1
                        if wanted is None or topic in wanted:
                            yield BagMessage(topic, kind, rec.log_time, rec.data)
                    elif isinstance(rec, Metadata):
                        if rec.name == "bearing_sim" and not self.metadata:
                            self.metadata = {str(k): str(v) for k, v in rec.metadata.items()}
                        elif rec.name == "bearing_sim.event" and path == self.files[0]:
                            self.events.append({str(k): str(v) for k, v in rec.metadata.items()})
                    elif isinstance(rec, DataEnd):
                        finished = True
                    elif isinstance(rec, Footer):
                        if rec.summary_start == 0:
                            self.cut = (f"{path.name} has no index: the recorder was killed or "
                                        "ran out of space; everything up to its last complete "
                                        "chunk is intact")
                        elif why := self._summary_damage(path, rec):
                            self.damage.append(f"{path.name}: {why}")
                        break
        except FileNotFoundError:
            raise BagError(f"{str(path)!r}: file listed in metadata.yaml is missing") from None
        except CRCValidationError as exc:
            # The data section's CRC, checked at DataEnd: every message has been read by
            # then, and a damaged chunk was already reported.
            if not self.damage:
                self.damage.append(f"{path.name}: data section CRC mismatch ({exc})")
        except Exception as exc:  # noqa: BLE001 - untrusted bytes: any parse failure is damage
            why = (str(exc) or type(exc).__name__)[:200]
            if count == 0 and not channels:
                raise BagError(f"{str(path)!r} is not a readable MCAP file: damaged or "
                               f"truncated before its first message ({why})") from None
            self.cut = (f"{path.name} is damaged after {count} messages ({why}); the messages "
                        "before are intact")
        else:
            if not finished and not self.cut:
                self.cut = f"{path.name} ends without a footer after {count} messages"


#: A log time this far past the last good one is damage, not a gap (the rig's largest
#: gap between recorded messages is one ground-truth period, 1 s).
MAX_JUMP_NS = 5_000_000_000


@dataclass
class Pacer:
    """Sorts log times into ones to wait for and ones to send at once.

    A log time outside the range metadata.yaml declares, earlier than the last
    good one, or more than ``MAX_JUMP_NS`` after it, is damage: it is counted
    (``anomalies``, with the first few in ``examples``) and must never be waited
    for, however far away it points.
    """

    time_range: tuple[int, int] | None = None
    last: int | None = None
    anomalies: int = 0
    examples: list = field(default_factory=list)

    def good(self, m: BagMessage) -> bool:
        t = m.log_time
        bad = ""
        if self.time_range is not None and not (self.time_range[0] <= t <= self.time_range[1]):
            bad = (f"outside the recorded range {self.time_range[0] * 1e-9:.3f}.."
                   f"{self.time_range[1] * 1e-9:.3f} s")
        elif self.last is not None and t < self.last:
            bad = f"earlier than the message before ({self.last * 1e-9:.3f} s)"
        elif self.last is not None and t - self.last > MAX_JUMP_NS:
            bad = f"{(t - self.last) * 1e-9:.3f} s after the message before"
        if bad:
            self.anomalies += 1
            if len(self.examples) < 3:
                self.examples.append(f"{m.topic} at log time {t * 1e-9:.6f} s: {bad}")
            return False
        self.last = t
        return True

    def report(self) -> str:
        if not self.anomalies:
            return ""
        return (f"{self.anomalies} messages with damaged log times were sent without waiting "
                f"(e.g. {'; '.join(self.examples)})")


def open_bag(path) -> Bag:
    """Open a bag directory (with metadata.yaml) or a bare ``.mcap`` file.

    Raises:
        BagError: missing, not a bag, or metadata.yaml unreadable.
    """
    p = Path(path)
    if not p.exists():
        raise BagError(f"{str(p)!r}: no such bag directory or file")
    if p.is_file():
        _check_magic(p)
        return Bag(p, [p])
    meta = p / "metadata.yaml"
    if not meta.exists():
        mcaps = sorted(p.glob("*.mcap"))
        if not mcaps:
            raise BagError(f"{str(p)!r}: not a bag directory (no metadata.yaml, no .mcap file)")
        for m in mcaps:
            _check_magic(m)
        return Bag(p, mcaps)
    try:
        if meta.stat().st_size > MAX_METADATA_BYTES:
            raise ValueError(f"{meta.stat().st_size} bytes, more than {MAX_METADATA_BYTES}")
        info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
        names = info["relative_file_paths"]
        if not isinstance(info, dict) or not isinstance(names, list) or not names:
            raise TypeError("relative_file_paths is not a list of files")
        for f in names:
            # Plain names of files inside the bag: never a path that leaves it.
            if not isinstance(f, str) or not f or "/" in f or "\\" in f or f in (".", ".."):
                raise TypeError(f"relative_file_paths entry {str(f)[:80]!r} is not a file "
                                "name inside the bag")
        files = [p / f for f in names]
    except (yaml.YAMLError, KeyError, TypeError, UnicodeDecodeError, ValueError) as exc:
        raise BagError(f"{str(meta)!r}: not a rosbag2 metadata file ({exc})") from None
    except OSError as exc:
        raise BagError(f"{str(meta)!r}: {exc.strerror or exc}") from None
    if info.get("storage_identifier") != "mcap":
        raise BagError(f"{str(meta)!r}: storage {info.get('storage_identifier')!r} is not mcap")
    for f in files:
        _check_magic(f)
    return Bag(p, files, yaml_info=info)


def _check_magic(path: Path) -> None:
    try:
        with open(path, "rb") as fh:
            head = fh.read(8)
    except OSError as exc:
        raise BagError(f"{str(path)!r}: {exc.strerror or exc}") from None
    if head != b"\x89MCAP0\r\n":
        raise BagError(f"{str(path)!r} is not an MCAP file (bad magic)")
