"""Dataset designs: what to generate, expanded into runs before anything runs.

A design (YAML, paths relative to the design file) names a base config, a
duration, the channels and format, a grid of dotted keys (every combination),
random factors drawn per run, repeats, a design seed, a split rule and,
optionally, scenarios. :func:`load_design` validates all of it, builds every
run's config, and refuses a bad design with a :class:`DesignError` that names
the key and what is allowed, so a mistake never surfaces halfway through a
cluster job.

Reproducibility. Run ``i`` is one grid *condition* (the grid values and the
scenario) and one repeat ``r``. Its random stream is
``SeedSequence(seed, spawn_key=(h(condition), r))`` with ``h`` a stable hash,
so what a run draws (its random factors and its ``sensor.seed``) depends only on
the design seed, its condition and its repeat: adding grid values or repeats
never changes an existing run's content. Its file depends only on its spec, so
the worker count, the order and resumes cannot change it.

Splits without leakage. Every repeat of a condition, whatever it drew, lands
in one split: ``{by: KEY, test: [...], val: [...]}`` assigns by the value of a
grid key, and ``{fractions: {train: .., val: .., test: ..}}`` shuffles the
conditions with the design seed and cuts them by the shares (largest
remainder), so even eight conditions give 6 / 1 / 1 for 0.7 / 0.15 / 0.15.
An installation (``installation.seed``, physics/installation.py) never spans
two splits either: as a grid key, fractions cut whole installations (every
condition of one goes together); drawn at random (``{integers: [lo, hi]}``
gives each run its own), a design in which one installation would land in two
splits is refused.
"""

from __future__ import annotations

import functools
import hashlib
import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..rig.config import ConfigError, KNOWN_KEYS, loads
from ..physics.names import ParameterError
from ..rig.scenario import ScenarioError, loads_scenario
from ..rig.session import OUTPUT_CHANNELS
from ..rig.yaml_text import malformed

__all__ = ["Design", "RunSpec", "DesignError", "load_design", "loads_design", "FORMATS",
           "CHANNEL_NAMES"]

FORMATS = ("npz", "mat")
#: Every channel a run can keep (``t`` is always written to NPZ).
CHANNEL_NAMES = tuple(sorted(OUTPUT_CHANNELS))
KEYS = ("base", "duration", "format", "channels", "seed", "repeats", "grid", "random", "split",
        "scenario", "name")
DISTRIBUTIONS = ("uniform", "loguniform", "choice", "integers")
#: The key whose value is one installation (physics/installation.py): no installation may
#: be in two splits, or a model learns it in training and meets it again in the test.
INSTALLATION = "installation.seed"
SPLITS = ("train", "val", "test")
MAX_RUNS = 1_000_000


class DesignError(ParameterError):
    """A design file that cannot be run; the message names the key and what is allowed."""


@dataclass(frozen=True)
class RunSpec:
    """Everything a worker needs for one run: plain data, so it pickles to any cluster."""

    index: int
    run_id: str
    base_yaml: str                  # the base config's text (workers need no shared path)
    overrides: dict                 # dotted key -> value, grid then random then seed
    duration: float                 # s
    fmt: str
    channels: tuple
    scenario_yaml: str              # "" for none
    scenario_name: str
    split: str
    condition: dict                 # the grid values (and scenario)
    repeat: int

    @property
    def file(self) -> str:
        """Path of the run's file, relative to the dataset directory."""
        return f"runs/{self.run_id}.{self.fmt}"

    def digest(self) -> str:
        """sha256 of what determines the file, to tell a stale file from a current one:
        of the JSON list ``[base_yaml, overrides, duration, fmt, channels, scenario_yaml,
        index]`` (keys sorted, anything else by its ``repr``). The hash of the list's
        head, up to the base's text, is kept per base, since every run of a design
        shares it (a run's digest then costs a third of its time)."""
        rest = _JSON.encode([self.overrides, self.duration, self.fmt, list(self.channels),
                            self.scenario_yaml, self.index])
        h = _digest_head(self.base_yaml).copy()
        h.update(rest[1:].encode())         # the list's other items, after its head's ", "
        return h.hexdigest()


#: The JSON encoder of digests and sidecars: ``json.dumps(..., sort_keys=True,
#: default=repr)``, made once.
_JSON = json.JSONEncoder(sort_keys=True, default=repr)


@functools.lru_cache(maxsize=16)
def _digest_head(base_yaml: str):
    """sha256 state after ``[`` and the base's JSON text and ``, `` (copy before use)."""
    return hashlib.sha256(("[" + _JSON.encode(base_yaml) + ", ").encode())


@dataclass(frozen=True)
class Design:
    """A validated design and its runs."""

    path: Path
    text: str
    runs: tuple
    grid_keys: tuple
    random_keys: tuple

    @property
    def simulated_seconds(self) -> float:
        return sum(r.duration for r in self.runs)


def _fail(key: str, message: str):
    raise DesignError(f"{key}: {message}")


def _keys(names) -> str:
    """``key 'a'`` or ``keys 'a', 'b'``, in sorted order."""
    names = sorted(names)
    return ("key " if len(names) == 1 else "keys ") + ", ".join(map(repr, names))


def _stable_hash(obj) -> int:
    """A 63-bit hash of a JSON-able object, the same on every machine and Python."""
    blob = json.dumps(obj, sort_keys=True, default=repr).encode()
    return int.from_bytes(hashlib.sha256(blob).digest()[:8], "big") >> 1


def _number(key: str, value, *, lo=None, positive=False, integer=False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        _fail(key, f"{value!r} must be a number")
    if integer and value != int(value):
        _fail(key, f"{value!r} must be a whole number")
    if not math.isfinite(value) or (positive and value <= 0) or (lo is not None and value < lo):
        bound = "> 0" if positive else f">= {lo}"
        _fail(key, f"{value!r} must be finite and {bound}")
    return value


def _read(path: Path, what: str) -> str:
    try:
        return path.read_text()
    except OSError as exc:
        _fail(what, f"cannot read {str(path)!r}: {exc.strerror}")


def _parse_random(spec: Any) -> dict:
    if not isinstance(spec, dict):
        _fail("random", "expected a mapping of dotted keys to {uniform|loguniform|choice|"
                        "integers: ...}")
    out = {}
    for key, dist in spec.items():
        where = f"random.{key}"
        if key not in KNOWN_KEYS:
            _fail(where, "not a config key")
        if not isinstance(dist, dict) or len(dist) != 1 or next(iter(dist)) not in DISTRIBUTIONS:
            _fail(where, "expected exactly one of {uniform: [lo, hi]}, {loguniform: [lo, hi]}, "
                         "{choice: [a, b, ...]}, {integers: [lo, hi]}")
        (kind, args), = dist.items()
        if not isinstance(args, list) or not args:
            _fail(f"{where}.{kind}", "expected a non-empty list")
        if kind in ("uniform", "loguniform", "integers"):
            if len(args) != 2:
                _fail(f"{where}.{kind}", f"{args!r}: expected [lo, hi]")
            lo, hi = (_number(f"{where}.{kind}", a, integer=kind == "integers") for a in args)
            if not lo < hi:
                _fail(f"{where}.{kind}", f"{args!r}: needs lo < hi")
            if kind == "loguniform" and lo <= 0:
                _fail(f"{where}.{kind}", f"{args!r}: needs 0 < lo")
        out[key] = (kind, args)
    return out


def _draw(rng: np.random.Generator, kind: str, args: list):
    if kind == "uniform":
        return float(rng.uniform(args[0], args[1]))
    if kind == "loguniform":
        return float(math.exp(rng.uniform(math.log(args[0]), math.log(args[1]))))
    if kind == "integers":                      # lo <= value < hi
        return int(rng.integers(int(args[0]), int(args[1])))
    return args[int(rng.integers(len(args)))]


def _key(condition: dict) -> str:
    return json.dumps(condition, sort_keys=True, default=repr)


def _split_rule(spec: Any, grid: dict):
    """A function (conditions, seed) -> {condition key: split name}."""
    if spec is None:
        return lambda conditions, seed: {_key(c): "train" for c in conditions}
    if not isinstance(spec, dict):
        _fail("split", "expected {by: KEY, test: [...]} or {fractions: {train: .., test: ..}}")
    if "by" in spec:
        extra = set(spec) - {"by", "test", "val"}
        if extra:
            _fail("split", f"unknown {_keys(extra)}; with 'by' it takes test and val")
        key = spec["by"]
        if key not in grid:
            _fail("split.by", f"{key!r} must be one of the grid keys ({', '.join(grid) or 'none'})"
                              ": splitting by a random factor would leak conditions")
        chosen = {}
        for name in ("test", "val"):
            values = spec.get(name, [])
            if not isinstance(values, list):
                _fail(f"split.{name}", "expected a list of values of " + key)
            for v in values:
                if v not in grid[key]:
                    _fail(f"split.{name}", f"{v!r} is not among grid.{key} = {grid[key]!r}")
                if v in chosen:
                    _fail(f"split.{name}", f"{v!r} is already in split {chosen[v]}")
                chosen[v] = name
        if not chosen:
            _fail("split", "give test (and optionally val) values of " + key)
        return lambda conditions, seed: {_key(c): chosen.get(c[key], "train")
                                         for c in conditions}
    if "fractions" in spec:
        if set(spec) != {"fractions"}:
            _fail("split", "fractions stands alone")
        fr = spec["fractions"]
        if not isinstance(fr, dict) or not fr or set(fr) - set(SPLITS):
            _fail("split.fractions", f"expected shares of {', '.join(SPLITS)}")
        shares = [(name, _number(f"split.fractions.{name}", fr[name], lo=0)) for name in SPLITS
                  if name in fr]
        if abs(sum(s for _, s in shares) - 1.0) > 1e-9:
            _fail("split.fractions", f"{fr!r}: the shares must add up to 1")

        def by_rank(conditions, seed):
            # Conditions in a seeded pseudo-random order, cut by the shares
            # (largest remainder), so even a small design gets every split it asks for.
            # With installation.seed in the grid the units cut are installations, each
            # with every condition it holds.
            if INSTALLATION in grid:
                units = [[c for c in conditions if c[INSTALLATION] == v]
                         for v in grid[INSTALLATION]]
            else:
                units = [[c] for c in conditions]
            order = sorted(units, key=lambda u: _stable_hash(["split", seed, u[0]]
                                                             if len(u) == 1 else
                                                             ["split", seed, u[0][INSTALLATION]]))
            n = len(order)
            counts = [math.floor(share * n) for _, share in shares]
            rest = sorted(range(len(shares)), key=lambda i: -(shares[i][1] * n - counts[i]))
            for i in rest[:n - sum(counts)]:
                counts[i] += 1
            out, k = {}, 0
            for (name, _), count in zip(shares, counts):
                for unit in order[k:k + count]:
                    for c in unit:
                        out[_key(c)] = name
                k += count
            return out
        return by_rank
    _fail("split", "expected 'by' or 'fractions'")


def loads_design(text: str, path: Path) -> Design:
    """Validate design YAML text (``path`` anchors its relative paths) and expand its runs."""
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise DesignError(malformed(str(path), exc)) from None
    if not isinstance(doc, dict):
        raise DesignError(f"{path}: expected a mapping with base, duration, grid, ...")
    try:
        return _expand(doc, text, path)
    except DesignError as exc:
        raise DesignError(f"{path}: {exc}") from None


def _expand(doc: dict, text: str, path: Path) -> Design:
    unknown = [k for k in doc if k not in KEYS]
    if unknown:
        _fail(", ".join(unknown), f"unknown {'key' if len(unknown) == 1 else 'keys'}; "
                                  f"a design has {', '.join(KEYS)}")
    here = path.parent
    if "base" not in doc or not isinstance(doc["base"], str):
        _fail("base", "required: the path of a ROS params YAML (relative to the design)")
    base_path = here / doc["base"]
    base_yaml = _read(base_path, "base")
    try:
        base_config = loads(base_yaml, source=str(base_path))
    except ConfigError as exc:
        _fail("base", str(exc))

    fmt = doc.get("format", "npz")
    if fmt not in FORMATS:
        _fail("format", f"{fmt!r}: one of {', '.join(FORMATS)}")
    channels = doc.get("channels", list(CHANNEL_NAMES))
    if not isinstance(channels, list) or not channels:
        _fail("channels", "expected a non-empty list")
    for c in channels:
        if c not in CHANNEL_NAMES:
            _fail("channels", f"{c!r}: one of {', '.join(CHANNEL_NAMES)}")
    seed = int(_number("seed", doc.get("seed", 0), lo=0, integer=True))
    repeats = int(_number("repeats", doc.get("repeats", 1), lo=1, integer=True))

    grid = doc.get("grid") or {}
    if not isinstance(grid, dict):
        _fail("grid", "expected a mapping of dotted keys to lists of values")
    for key, values in grid.items():
        if key != "scenario" and key not in KNOWN_KEYS:
            _fail(f"grid.{key}", "not a config key (or 'scenario')")
        if not isinstance(values, list) or not values:
            _fail(f"grid.{key}", "expected a non-empty list of values")
        if len(set(map(repr, values))) != len(values):
            _fail(f"grid.{key}", f"{values!r} repeats a value; use repeats for repetitions")
    random = _parse_random(doc.get("random") or {})
    both = set(grid) & set(random)
    if both:
        _fail(", ".join(f"random.{k}" for k in sorted(both)),
              "in the grid too; a key is either")
    split_rule = _split_rule(doc.get("split"), grid)

    # Scenarios: one for every run, or a grid key of files.
    scenarios = {}
    names = grid.get("scenario", [doc["scenario"]] if doc.get("scenario") else [])
    for name in names:
        if not isinstance(name, str):
            _fail("scenario", f"{name!r}: expected a scenario file path")
        scen_text = _read(here / name, "scenario")
        try:
            scenarios[name] = (scen_text, loads_scenario(scen_text, source=name))
        except ScenarioError as exc:
            _fail("scenario", str(exc))
    if "duration" in doc:
        duration = _number("duration", doc["duration"], positive=True)
    elif scenarios:
        duration = None                        # each run lasts its scenario
    else:
        _fail("duration", "required (s per run), unless a scenario gives the length")

    keys = [k for k in grid if k != "scenario"]
    combos = list(itertools.product(*(grid[k] for k in keys))) if keys else [()]
    scen_list = list(scenarios) or [""]
    n = len(combos) * len(scen_list) * repeats
    if n > MAX_RUNS:
        _fail("grid", f"{n} runs: at most {MAX_RUNS} in one design")
    conditions = []
    for combo in combos:
        for scen in scen_list:
            condition = dict(zip(keys, combo))
            if scen:
                condition["scenario"] = scen
            conditions.append(condition)
    split_of = split_rule(conditions, seed)
    runs = []
    index = 0
    for condition in conditions:
        scen = condition.get("scenario", "")
        for r in range(repeats):
            rng = np.random.default_rng(np.random.SeedSequence(
                seed, spawn_key=(_stable_hash(condition), r)))
            overrides = dict(condition)
            overrides.pop("scenario", None)
            for key in sorted(random):
                overrides[key] = _draw(rng, *random[key])
            if "sensor.seed" not in overrides:
                overrides["sensor.seed"] = int(rng.integers(2**62))
            run_duration = duration
            if run_duration is None:
                cfg = base_config.with_overrides(overrides)
                run_duration = scenarios[scen][1].length(cfg.speed.initial,
                                                         cfg.speed.max_acceleration)
                if run_duration <= 0:
                    _fail("duration", f"scenario {scen!r} has no length; give duration")
            run = RunSpec(index=index, run_id=f"{index:05d}", base_yaml=base_yaml,
                          overrides=overrides, duration=float(run_duration), fmt=fmt,
                          channels=tuple(channels),
                          scenario_yaml=scenarios[scen][0] if scen else "",
                          scenario_name=scen, split=split_of[_key(condition)],
                          condition=condition, repeat=r)
            _check_run(base_config, run)
            runs.append(run)
            index += 1
    _check_installations(runs)
    return Design(path=path, text=text, runs=tuple(runs), grid_keys=tuple(keys),
                  random_keys=tuple(sorted(random)))


def _check_installations(runs) -> None:
    """Refuse a design that puts one installation in two splits (a leak)."""
    splits: dict = {}
    for run in runs:
        seed = run.overrides.get(INSTALLATION)
        if seed is None or int(seed) < 0:
            continue
        first = splits.setdefault(int(seed), (run.split, run.run_id))
        if first[0] != run.split:
            _fail(INSTALLATION, f"installation {int(seed)} is in split {first[0]} (run "
                                f"{first[1]}) and in split {run.split} (run {run.run_id}): a "
                                "model would meet in the test an installation it trained on; "
                                "split by installation.seed, or draw it with {integers: [lo, "
                                "hi]} over a range wide enough for one per run")


def _check_run(base_config, run: RunSpec) -> None:
    """Every run's config is valid before anything runs."""
    try:
        base_config.with_overrides(run.overrides)
    except (ConfigError, ParameterError) as exc:
        where = ", ".join(f"{k}={v!r}" for k, v in run.condition.items()) or "every run"
        _fail("grid" if run.condition else "random", f"run {run.run_id} ({where}): {exc}")


def load_design(path) -> Design:
    """Read, validate and expand a design file (raises DesignError)."""
    p = Path(path)
    return loads_design(_read(p, "design"), p)
