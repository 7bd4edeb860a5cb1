"""Read the rig's recordings back: messages, the embedded config and events.

Reading is sequential and tolerant: a recording whose writer was killed ends
in a provisional trailer instead of a summary. It is read up to its last
complete chunk and reported as cut. A file that is not MCAP, or is damaged
before its first message, gives a :class:`BagError` naming the file.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

import yaml
from mcap.exceptions import McapError
from mcap.records import Channel, DataEnd, Footer, Message, Metadata, Schema
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader

__all__ = ["Bag", "BagError", "BagMessage", "open_bag"]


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
    metadata: dict = field(default_factory=dict)       # the bearing_sim record
    events: list[dict] = field(default_factory=list)

    @property
    def state(self) -> str:
        """``complete``, ``recording`` (writer still open or killed) or ``unknown``."""
        custom = (self.yaml_info.get("custom_data") or {})
        return custom.get("bearing_sim.state", "unknown")

    def topics(self) -> dict[str, str]:
        """topic -> type: from metadata.yaml, else the MCAP summary, else the first records."""
        found = {t["topic_metadata"]["name"]: t["topic_metadata"]["type"]
                 for t in self.yaml_info.get("topics_with_message_count", [])}
        if found:
            return found
        for path in self.files:
            try:
                with open(path, "rb") as fh:
                    summary = make_reader(fh).get_summary()
            except (McapError, OSError, ValueError):
                summary = None
            if summary is not None:
                for ch in summary.channels.values():
                    found[ch.topic] = summary.schemas[ch.schema_id].name
                continue
            schemas = {}
            with open(path, "rb") as fh:
                try:
                    for i, rec in enumerate(StreamReader(fh).records):
                        if isinstance(rec, Schema):
                            schemas[rec.id] = rec.name
                        elif isinstance(rec, Channel):
                            found[rec.topic] = schemas.get(rec.schema_id, "")
                        if i > 5000:
                            break
                except (McapError, ValueError, EOFError, OSError):
                    pass
        return found

    def messages(self, topics=None) -> Iterator[BagMessage]:
        """Every message in log order within each file, files in order.

        ``self.cut`` tells afterwards whether the recording ended early.
        """
        wanted = set(topics) if topics else None
        self.cut = ""
        self.events = []
        for path in self.files:
            yield from self._read_file(path, wanted)
        if not self.cut and self.state == "recording":
            self.cut = ("metadata.yaml says the recording never finished (the recorder was "
                        "killed or is still running)")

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

    def _read_file(self, path: Path, wanted) -> Iterator[BagMessage]:
        schemas: dict[int, str] = {}
        channels: dict[int, tuple[str, str]] = {}
        count = 0
        finished = False
        try:
            with open(path, "rb") as fh:
                reader = StreamReader(fh, skip_magic=False, emit_chunks=False)
                for rec in reader.records:
                    if isinstance(rec, Schema):
                        schemas[rec.id] = rec.name
                    elif isinstance(rec, Channel):
                        channels[rec.id] = (rec.topic, schemas.get(rec.schema_id, ""))
                    elif isinstance(rec, Message):
                        topic, kind = channels[rec.channel_id]
                        count += 1
                        if wanted is None or topic in wanted:
                            yield BagMessage(topic, kind, rec.log_time, rec.data)
                    elif isinstance(rec, Metadata):
                        if rec.name == "bearing_sim" and not self.metadata:
                            self.metadata = dict(rec.metadata)
                        elif rec.name == "bearing_sim.event" and path == self.files[0]:
                            self.events.append(dict(rec.metadata))
                    elif isinstance(rec, DataEnd):
                        finished = True
                    elif isinstance(rec, Footer):
                        if rec.summary_start == 0:
                            self.cut = (f"{path.name} has no index: the recorder was killed or "
                                        "ran out of space; everything up to its last complete "
                                        "chunk is intact")
                        break
        except FileNotFoundError:
            raise BagError(f"{str(path)!r}: file listed in metadata.yaml is missing") from None
        except (McapError, ValueError, KeyError, OSError, EOFError) as exc:
            why = str(exc) or type(exc).__name__
            if count == 0 and not channels:
                raise BagError(f"{str(path)!r} is not a readable MCAP file: damaged or "
                               f"truncated before its first message ({why})") from None
            self.cut = (f"{path.name} is damaged after {count} messages ({why}); the messages "
                        "before are intact")
        else:
            if not finished and not self.cut:
                self.cut = f"{path.name} ends without a footer after {count} messages"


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
        info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
        files = [p / f for f in info["relative_file_paths"]]
    except (yaml.YAMLError, KeyError, TypeError) as exc:
        raise BagError(f"{str(meta)!r}: not a rosbag2 metadata file ({exc})") from None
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
