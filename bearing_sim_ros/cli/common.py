"""What every command family of ``bearing-sim`` shares: the error type, the config
from ``--config`` and ``--set``, atomic writes and the recorder."""

from __future__ import annotations

import logging
from pathlib import Path

from ..rig.config import load_config, parse_overrides


log = logging.getLogger("bearing_sim_ros.cli")

class CliError(Exception):
    """A user error: printed as one line, exit status 2."""


def _config(args):
    overrides = parse_overrides([item for group in (args.set or []) for item in group])
    if getattr(args, "sample_rate", None):
        overrides["sampling.rate"] = args.sample_rate
    return load_config(args.config, overrides)


def _write_atomic(path: Path, write) -> None:
    """Call ``write(tmp_path)`` then rename onto ``path``; no partial file is ever left."""
    path = Path(path)
    if path.parent and not path.parent.exists():
        raise CliError(f"cannot write {str(path)!r}: directory {str(path.parent)!r} does not "
                       "exist")
    tmp = path.with_name(f".{path.stem}.partial{path.suffix}")   # keeps the format suffix
    try:
        write(tmp)
        tmp.replace(path)
    except OSError as exc:
        raise CliError(f"cannot write {str(path)!r}: {exc.strerror or exc}") from None
    finally:
        if tmp.exists():
            tmp.unlink()


def _open_recorder(path, cfg, source, node="/bearing_sim", start_sample=0, scenario=None):
    from ..io.recorder import (BagRecorder, RecorderError, RecordingSink, recording_metadata,
                              static_messages)

    c = cfg.rig
    try:
        recorder = BagRecorder(path, recording_metadata(
            cfg, source=source, node=node, start_sample=start_sample,
            scenario=scenario.text if scenario is not None else ""),
                               chunk_size=c.record_chunk_size, compression=c.record_compression,
                               max_bytes=c.record_max_bytes, max_duration=c.record_max_duration,
                               static=static_messages(cfg, start_sample / cfg.sampling.rate))
    except RecorderError as exc:
        raise CliError(str(exc)) from None
    return RecordingSink(recorder, node=node, min_free_bytes=c.record_min_free_bytes)


class _NotRecording(Exception):
    """Stands for RecorderError where nothing records (the recorder stays unimported), and
    for RerunError where nothing views."""
