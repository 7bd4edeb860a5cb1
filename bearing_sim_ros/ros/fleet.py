"""A fleet of rigs for one launch file: namespaces, seeds, overrides and recordings.

``launch/fleet.launch.py`` turns what :func:`fleet` returns into one node per
rig. Kept apart from the launch file, and free of ROS imports, so a test can
check a fleet's structure where ``launch_ros`` is not installed.

A fleet file lists rigs, each with optional fields::

    rigs:
      - name: inner_007            # namespace (default rig<i>); [A-Za-z][A-Za-z0-9_]*
        set: {fault.type: inner, fault.diameter: 1.778e-4}
        seed: 12                   # sensor.seed (default: the fleet seed + i)
        record: true               # record to <record_dir>/<name> (default: when record_dir)
      - name: healthy
        set: {fault.type: none}

Every ``set`` is checked against the base config as ``--set`` would be, so an
unknown key or a non-physical value stops the launch with the rig's name.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from ..rig.config import ConfigError, load_config
from ..physics.params import ParameterError

__all__ = ["FleetError", "FleetRig", "fleet", "find_fleet_file", "load_fleet_file"]

_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")
_FIELDS = {"name", "set", "seed", "record"}


class FleetError(ValueError):
    """A fleet that cannot be launched: the message names the rig and the problem."""


@dataclass(frozen=True)
class FleetRig:
    """One rig of a fleet: where it lives and what differs from the base config."""

    name: str
    namespace: str
    seed: int
    overrides: dict = field(default_factory=dict)   # dotted key -> value (seed and record)
    record_path: str = ""

    def parameters(self) -> dict:
        """The ROS parameters this rig adds to the base params file."""
        return {**self.overrides, "sensor.seed": self.seed,
                **({"record_path": self.record_path} if self.record_path else {})}


def find_fleet_file(path, share_dir=None) -> Path:
    """Where the fleet file ``path`` is: as given (relative to the current directory), else
    a relative path inside ``share_dir`` (the package's share directory, where a ROS
    install puts ``config/fleets/``). FleetError naming both places if neither has it."""
    given = Path(path).expanduser()
    if given.is_file():
        return given
    tried = [str(given.resolve())]
    if share_dir and not given.is_absolute():
        shared = Path(share_dir) / given
        if shared.is_file():
            return shared
        tried.append(str(shared))
    raise FleetError(f"fleet file {str(path)!r} not found (looked at {' and '.join(tried)})")


def load_fleet_file(path) -> list[dict]:
    """The ``rigs`` list of a fleet file (FleetError if it is not one)."""
    try:
        doc = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise FleetError(f"fleet file {str(path)!r}: {exc}") from None
    rigs = doc.get("rigs") if isinstance(doc, dict) else None
    if not isinstance(rigs, list) or not rigs:
        raise FleetError(f"fleet file {str(path)!r}: expected a non-empty list under 'rigs'")
    return rigs


def fleet(config, count: int = 0, faults=None, seed: int = 1, record_dir: str = "",
          namespace_prefix: str = "rig", share_dir=None) -> list[FleetRig]:
    """The rigs of a fleet.

    Args:
        config: the base params file every rig loads.
        count: number of rigs; 0 takes one per entry of ``faults``. With no
            ``faults``, ``count`` rigs of the base config differ by seed only.
        faults: a fleet file path, or its ``rigs`` list.
        seed: ``sensor.seed`` of the first rig; rig i gets ``seed + i``
            unless its entry names one.
        record_dir: when set, each rig records to ``<record_dir>/<name>``
            (an entry's ``record: false`` opts out).
        namespace_prefix: default names are ``<prefix><i>``.
        share_dir: where a relative ``faults`` path is also looked for when the current
            directory does not have it (the launch file passes the package's share).

    Raises:
        FleetError: naming the rig and what is wrong.
    """
    entries = (load_fleet_file(find_fleet_file(faults, share_dir))
               if isinstance(faults, (str, Path)) and str(faults) else list(faults or []))
    count = int(count)
    if count < 0:
        raise FleetError(f"count = {count}: must be >= 0")
    if not entries and count == 0:
        raise FleetError("count = 0 and no faults file: nothing to launch")
    if entries and count > len(entries):
        raise FleetError(f"count = {count}: the faults file lists only {len(entries)} rigs")
    entries = entries[:count] if (entries and count) else (entries or [{}] * count)
    base = load_config(config)
    out, names = [], set()
    for i, entry in enumerate(entries):
        where = f"rig {i}"
        if not isinstance(entry, dict):
            raise FleetError(f"{where}: expected a mapping with name/set/seed/record, got "
                             f"{entry!r}")
        unknown = set(entry) - _FIELDS
        if unknown:
            raise FleetError(f"{where}: unknown field(s) {sorted(unknown)}; allowed: "
                             f"{sorted(_FIELDS)}")
        name = str(entry.get("name", f"{namespace_prefix}{i}"))
        where = f"rig {i} ({name})"
        if not _NAME.match(name):
            raise FleetError(f"{where}: name must match [A-Za-z][A-Za-z0-9_]* (a namespace)")
        if name in names:
            raise FleetError(f"{where}: the name is used twice")
        names.add(name)
        overrides = entry.get("set") or {}
        if not isinstance(overrides, dict):
            raise FleetError(f"{where}: 'set' must map dotted keys to values")
        rig_seed = entry.get("seed", seed + i)
        if isinstance(rig_seed, bool) or not isinstance(rig_seed, int) or rig_seed < 0:
            raise FleetError(f"{where}: seed = {rig_seed!r}: must be an integer >= 0")
        record = entry.get("record", bool(record_dir))
        if record and not record_dir:
            raise FleetError(f"{where}: record: true needs record_dir")
        path = str(Path(record_dir) / name) if record else ""
        try:
            base.with_overrides({**overrides, "sensor.seed": rig_seed})
        except (ParameterError, ConfigError) as exc:
            raise FleetError(f"{where}: {exc}") from None
        out.append(FleetRig(name=name, namespace=f"/{name}", seed=rig_seed,
                            overrides=dict(overrides), record_path=path))
    return out
