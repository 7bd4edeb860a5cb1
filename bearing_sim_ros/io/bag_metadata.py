"""What a recording says about itself: rosbag2's metadata.yaml, and the ``bearing_sim``
metadata record that lets ``bearing-sim regenerate`` make it again.

metadata.yaml is dumped once per finished file and spliced: a long recording's
refresh does not dump every file's entry again (:func:`file_lines`).
"""

from __future__ import annotations

import yaml

from .. import __version__
from .ros_types import TRANSIENT_LOCAL_TOPICS, TYPE_HASHES, qos_profiles

__all__ = ["metadata_text", "file_lines", "recording_metadata", "static_messages",
           "resolve_topic"]

SAFE_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
_NAMES_KEY = "  relative_file_paths:\n"
_FILES_KEY = "  files:\n"


def _file_entry(f) -> dict:
    return {
        "path": f.name,
        "starting_time": {"nanoseconds_since_epoch": f.start or 0},
        "duration": {"nanoseconds": max(0, f.end - (f.start or 0))},
        "message_count": f.count,
    }

def _dump(info: dict) -> str:
    return yaml.dump({"rosbag2_bagfile_information": info}, Dumper=SAFE_DUMPER,
                     sort_keys=False)

def file_lines(f) -> tuple[str, str]:
    """metadata.yaml's lines for ``f``: its item in relative_file_paths, and in files."""
    text = _dump({"relative_file_paths": [f.name], "files": [_file_entry(f)]})
    lines = text.splitlines(keepends=True)
    at = lines.index(_FILES_KEY)
    return "".join(lines[2:at]), "".join(lines[at + 1:])


def metadata_text(rec, state: str) -> str:
    """The whole metadata.yaml of the recorder ``rec`` (a BagRecorder) in ``state``."""
    starts = [f.start for f in rec.files if f.start is not None]
    start = min(starts) if starts else 0
    end = max((f.end for f in rec.files), default=0)
    info = {
        "version": 9,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": max(0, end - start)},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(rec.counts.values()),
        "topics_with_message_count": [{
            "topic_metadata": {
                "name": topic, "type": kind, "serialization_format": "cdr",
                "offered_qos_profiles": qos_profiles(
                    rec.qos_depth, transient_local=topic in TRANSIENT_LOCAL_TOPICS),
                "type_description_hash": TYPE_HASHES[kind],
            },
            "message_count": rec.counts[topic],
        } for topic, kind in rec.topics.items()],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [],      # spliced in below
        "files": [],
        "custom_data": {"bearing_sim.state": state, "bearing_sim.version": __version__},
        "ros_distro": "jazzy",
    }
    # Both lists: the finished files' lines (dumped once each), then the open file's.
    names, entries = rec._finished_names, rec._finished_entries
    if rec.current.stream is not None:
        more = file_lines(rec.current)
        names, entries = names + more[0], entries + more[1]
    text = _dump(info)
    if names:
        text = text.replace("  relative_file_paths: []\n", _NAMES_KEY + names, 1)
        text = text.replace("  files: []\n", _FILES_KEY + entries, 1)
    return text


def recording_metadata(config, *, source: str, node: str, start_sample: int = 0,
                       scenario: str = "") -> dict:
    """The ``bearing_sim`` metadata record: enough to regenerate the recording."""
    import datetime

    return {
        "config": config.to_yaml(),
        "scenario": scenario,
        "version": __version__,
        "seed": str(config.sensor.seed),
        "sample_rate": str(config.sampling.rate),
        "block_size": str(config.sampling.block_size),
        "start_sample": str(start_sample),
        "node": node,
        "source": source,
        "created_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }


def static_messages(config, time: float = 0.0) -> list[tuple[str, str, bytes]]:
    """What every file of a recording of ``config`` starts with: ``/tf_static``."""
    from .scene import tf_static

    tf = tf_static(config, time)
    return [(tf.topic, tf.type, tf.cdr)]


def resolve_topic(topic: str, node: str) -> str:
    """Absolute name of a rig topic: ``right/accel`` -> ``/bearing_sim/right/accel``."""
    return topic if topic.startswith("/") else f"{node.rstrip('/')}/{topic}"
