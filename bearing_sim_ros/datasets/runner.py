"""One dataset run, as a worker executes it: simulate, write the file, report its row.

:func:`execute` is what the engine sends to every Dask worker. It needs only
the :class:`~.design.RunSpec` (plain data) and the dataset directory, which
every worker must see at the same path. It drives the same :class:`~..rig.Rig`
as the node and ``simulate`` (so scenarios behave alike), but builds no ROS
messages, and writes each block to disk as it comes (straight into the NPZ;
through a spool for MAT), so a run's memory does not grow with its duration.

A run that fails (a config that diverges, a full disk) is reported in its row
with ``status: failed`` and the error, never raised: one bad run must not
stop the others.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import os
from pathlib import Path

import numpy as np

from .. import __version__
from .design import _JSON, RunSpec
from ..rig.session import CHANNEL_COLUMNS
from .writers import G, ChannelSpool, NpzWriter, write_mat, write_record

__all__ = ["execute", "execute_batch", "sha256_of", "simulated_rate", "TRUTH_COLUMNS"]

#: Characteristic frequencies at the run's speed, as manifest columns.
TRUTH_COLUMNS = {"f_r_hz": "shaft", "ftf_hz": "ftf", "bpfo_hz": "bpfo", "bpfi_hz": "bpfi",
                 "two_bsf_hz": "two_bsf"}


def sha256_of(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def base_row(spec: RunSpec) -> dict:
    """The columns a run has whether or not it succeeds."""
    row = {"run_id": spec.run_id, "index": spec.index, "file": spec.file, "status": "pending",
           "error": "", "split": spec.split, "seed": int(spec.overrides["sensor.seed"]),
           "sha256": "", "label": "", "repeat": spec.repeat, "scenario": spec.scenario_name,
           "duration_s": spec.duration}
    row.update(spec.overrides)          # the grid values, the random draws, the sensor seed
    return row


@functools.lru_cache(maxsize=16)
def _base(text: str):
    """The design's base config, parsed and validated once per worker process (a Config
    is frozen, so every run may share it; each run's overrides make a new one)."""
    from ..rig.config import loads

    return loads(text, source="base")


def simulated_rate(spec: RunSpec) -> float:
    """The rate ``spec``'s run is simulated at (``sampling.rate × sampling.oversample``,
    Hz), which with its duration says what it costs; 48 kHz if its base does not parse
    (the run will fail, and say why, on its worker)."""
    try:
        sampling = _base(spec.base_yaml).sampling
    except ValueError:
        return 48000.0
    rate = spec.overrides.get("sampling.rate", sampling.rate)
    over = spec.overrides.get("sampling.oversample", sampling.oversample)
    try:
        return max(0.0, float(rate) * float(over))
    except (TypeError, ValueError):
        return 48000.0


def execute_batch(specs: list[RunSpec], out_dir: str) -> list[dict]:
    """:func:`execute` each of ``specs`` in turn (one Dask task); their manifest rows."""
    return [execute(spec, out_dir) for spec in specs]


def _mkdir(path: str) -> None:
    """``path`` made if it is not there (its parent must be)."""
    try:
        os.mkdir(path)
    except FileExistsError:
        pass


def execute(spec: RunSpec, out_dir: str) -> dict:
    """Simulate ``spec`` into ``out_dir``/runs and return its manifest row."""
    from ..physics.kinematics import characteristic_frequencies
    from ..rig.frontend import Rig
    from ..rig.scenario import loads_scenario

    out = os.fspath(out_dir)        # plain strings: pathlib's objects cost a run some 10 us
    row = base_row(spec)
    writer = None
    try:
        cfg = _base(spec.base_yaml).with_overrides(spec.overrides)
        scenario = loads_scenario(spec.scenario_yaml, spec.scenario_name) \
            if spec.scenario_yaml else None
        rig = Rig(cfg, scenario=scenario)
        session = rig.session
        n = cfg.sampling.block_size
        n_blocks = max(1, math.ceil(round(spec.duration * cfg.sampling.rate, 6) / n))
        target = os.path.join(out, spec.file)
        tmp = os.path.join(out, ".tmp")   # partial files never sit in runs/, even if killed
        if spec.fmt == "npz":         # written in place, block by block
            columns = {name: CHANNEL_COLUMNS[name] for name in ("t",) + spec.channels}
            try:
                writer = NpzWriter(target, n_blocks * n, columns, tmp_dir=tmp)
            except FileNotFoundError:  # the first run here (or .tmp was removed since)
                _mkdir(tmp)
                writer = NpzWriter(target, n_blocks * n, columns, tmp_dir=tmp)
        else:                          # spooled, then handed to scipy's MAT writer
            _mkdir(tmp)
            writer = ChannelSpool(tmp, n_blocks * n, ("right/accel", "left/accel"))
        for _ in range(n_blocks):
            rig.before_block()
            block = session.advance()
            writer.append({**block.channels, "t": block.t})
        if spec.fmt == "npz":
            writer.finish({"config": np.array(cfg.to_yaml()), "version": np.array(__version__),
                          "run_id": np.array(spec.run_id)})
        else:
            writer.finish()
            write_mat(target, spec.index, writer.load("right/accel")[:, 1] / G,
                      writer.load("left/accel")[:, 1] / G,
                      cfg.speed.initial * 60.0 / (2.0 * math.pi),
                      f"MATLAB 5.0 MAT-file, bearing_sim_ros {__version__}, run {spec.run_id}")
        truth = session.ground_truth()
        b = cfg.bearing
        freqs = characteristic_frequencies(cfg.speed.initial, b.pitch_diameter, b.ball_diameter,
                                           b.ball_count, b.contact_angle)
        first = truth.faults[0] if truth.faults else None
        row.update({
            "status": "ok", "sha256": writer.sha256 if spec.fmt == "npz" else sha256_of(target),
            "label": first.defect.kind if first else "none",
            "fault_bearing": first.defect.bearing if first else "",
            "fault_diameter_m": first.defect.diameter if first else 0.0,
            "onset_s": first.onset if first else -1.0,
            "load_zone_fraction": first.load_fraction if first else 0.0,
            "fault_count": len(truth.faults),
            # Every fault of a combined-fault run, for multi-label tasks: kind@bearing.
            "faults": ",".join(f"{f.defect.kind}@{f.defect.bearing}" for f in truth.faults),
            "speed_rad_s": cfg.speed.initial, "speed_end_rad_s": truth.speed,
            "sample_rate_hz": cfg.sampling.rate, "samples": n_blocks * n,
            **{col: getattr(freqs, attr) for col, attr in TRUTH_COLUMNS.items()},
        })
        sidecar = target[:-len(spec.fmt)] + "json"       # runs/<id>.json
        payload = _JSON.encode({"digest": spec.digest(), "row": row})
        # Written in place: a torn sidecar is no JSON, and resumable() runs its run again.
        write_record(sidecar, payload.encode())
    except Exception as exc:  # noqa: BLE001 - a failed run is data, not a crash
        text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        row.update({"status": "failed", "error": f"{type(exc).__name__}: {text}"})
    finally:
        if writer is not None:
            writer.discard()
    return row


def resumable(spec: RunSpec, out_dir: Path) -> dict | None:
    """The finished row of ``spec`` if its file and sidecar are there and agree, else None."""
    target = out_dir / spec.file
    sidecar = target.with_suffix(".json")
    if not (target.is_file() and sidecar.is_file()):
        return None
    try:
        saved = json.loads(sidecar.read_text())
    except (OSError, ValueError):
        return None
    row = saved.get("row", {})
    if saved.get("digest") != spec.digest() or row.get("status") != "ok":
        return None
    if sha256_of(target) != row.get("sha256"):
        return None
    return row
