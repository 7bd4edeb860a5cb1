"""Split rules that cannot leak, for the windows of a dataset.

A rule assigns whole runs to ``train``, ``val`` and ``test``, so no window shares
a run with a window of another split, and every rule but the leaky one refuses
an assignment that would put one installation (``installation.seed``: the rig's
bearing, as it was fitted) in two splits:

* ``design``: the split the design gave each run (its own rule, checked when the
  design was loaded);
* ``by_run``: runs shuffled (seeded) and cut by fractions;
* ``by_installation``: installations shuffled and cut by fractions, every run of
  one going with it;
* ``by_condition``: the runs whose value of a key (``speed.initial``, a load, a
  scenario) is among the values named go to ``test``;
* ``by_severity``: the same for ``fault.diameter`` (sizes held out);
* ``leaky_random_windows``: windows, not runs, drawn at random into the splits,
  the way the field's leaky benchmarks do it. Only under this name, for
  comparison: neighbouring windows of one run land on both sides (with a hop
  under the length, the same samples), and the rule says so when used.

Written as text for the command line: ``by_run``, ``by_installation:test=0.2,val=0.1``,
``by_condition:speed.initial=181.16,183.26``, ``by_severity:5.334e-4``,
``leaky_random_windows:test=0.2``.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np

__all__ = ["SplitRule", "SplitError", "RULES", "assign", "LeakWarning"]

RULES = ("design", "by_run", "by_installation", "by_condition", "by_severity",
         "leaky_random_windows")
SPLITS = ("train", "val", "test")


class SplitError(ValueError):
    """A split rule that cannot be followed: names the rule, the key and what is allowed."""


class LeakWarning(UserWarning):
    """The leaky rule is in use: test windows share runs (and samples) with training ones."""


@dataclass(frozen=True)
class SplitRule:
    name: str = "design"
    fractions: dict = field(default_factory=lambda: {"train": 0.8, "test": 0.2})
    key: str = ""
    values: tuple = ()
    seed: int = 0

    def __post_init__(self):
        if self.name not in RULES:
            raise SplitError(f"split rule {self.name!r}: one of {', '.join(RULES)}")
        bad = [k for k in self.fractions if k not in SPLITS]
        if bad:
            raise SplitError(f"split {bad[0]!r} in {self.name}: the splits are "
                             f"{', '.join(SPLITS)}")
        if any(not (0 <= v <= 1) for v in self.fractions.values()) or \
                abs(sum(self.fractions.values()) - 1) > 1e-9 and self.name in (
                    "by_run", "by_installation", "leaky_random_windows"):
            raise SplitError(f"{self.name} fractions {self.fractions}: each in [0, 1], summing "
                             "to 1")
        if self.name in ("by_condition", "by_severity") and not self.values:
            raise SplitError(f"{self.name}: name the held-out values, e.g. "
                             + ("by_condition:speed.initial=181.16" if self.name == "by_condition"
                                else "by_severity:5.334e-4"))
        if self.leaky:
            warnings.warn("split rule leaky_random_windows: windows of one run land in "
                          "train and test alike (with hop < length, the same samples); the "
                          "scores it gives are inflated, and it exists only to show by "
                          "how much", LeakWarning, stacklevel=3)

    @property
    def leaky(self) -> bool:
        return self.name == "leaky_random_windows"

    @classmethod
    def parse(cls, text: str, seed: int = 0) -> "SplitRule":
        name, _, rest = text.partition(":")
        name = name.strip()
        if name not in RULES:
            raise SplitError(f"--split {text!r}: the rule is one of {', '.join(RULES)}")
        if name in ("design",):
            return cls(name, seed=seed)
        if name in ("by_run", "by_installation", "leaky_random_windows"):
            if not rest:
                return cls(name, seed=seed)
            fr = {}
            for part in rest.split(","):
                k, eq, v = part.partition("=")
                try:
                    fr[k.strip()] = float(v)
                except ValueError:
                    raise SplitError(f"--split {text!r}: expected SPLIT=FRACTION, e.g. "
                                     f"{name}:test=0.2,val=0.1") from None
                if not eq:
                    raise SplitError(f"--split {text!r}: expected SPLIT=FRACTION")
            fr.setdefault("train", 1.0 - sum(v for k, v in fr.items() if k != "train"))
            return cls(name, fractions=fr, seed=seed)
        if name == "by_severity":
            key, values = "fault.diameter", rest
        else:
            key, eq, values = rest.partition("=")
            if not eq:
                raise SplitError(f"--split {text!r}: expected by_condition:KEY=V1,V2")
        try:
            vals = tuple(float(v) if _is_number(v) else v.strip() for v in values.split(",")
                         if v.strip())
        except ValueError:
            raise SplitError(f"--split {text!r}: the values are numbers or names") from None
        return cls(name, key=key.strip(), values=vals, seed=seed)

    def window_splits(self, n: int) -> np.ndarray:
        """The leaky rule's split of ``n`` windows (seeded)."""
        rng = np.random.default_rng(self.seed)
        return _cut(rng.permutation(n), self.fractions, n)


def _is_number(v: str) -> bool:
    try:
        float(v)
        return True
    except ValueError:
        return False


def _cut(order: np.ndarray, fractions: dict, n: int) -> np.ndarray:
    """Split names of ``n`` items, cut in ``order`` by the fractions (largest remainder)."""
    names = [s for s in SPLITS if fractions.get(s, 0) > 0]
    raw = [fractions[s] * n for s in names]
    counts = [int(math.floor(r)) for r in raw]
    for i in sorted(range(len(names)), key=lambda i: raw[i] - counts[i], reverse=True):
        if sum(counts) >= n:
            break
        counts[i] += 1
    out = np.empty(n, dtype=object)
    pos = 0
    for s, c in zip(names, counts):
        out[order[pos:pos + c]] = s
        pos += c
    return out.astype(str)


def _installation(row) -> int:
    v = row.get("installation.seed")
    return int(v) if v is not None and not (isinstance(v, float) and math.isnan(v)) else -1


def assign(rows, rule: SplitRule) -> list[str]:
    """The split of each manifest row under ``rule`` (runs whole; installations whole)."""
    if rule.leaky:
        raise SplitError("leaky_random_windows splits windows, not runs: use WindowDataset")
    if rule.name == "design":
        out = [r["split"] for r in rows]
    elif rule.name == "by_run":
        rng = np.random.default_rng(rule.seed)
        out = list(_cut(rng.permutation(len(rows)), rule.fractions, len(rows)))
    elif rule.name == "by_installation":
        seeds = [_installation(r) for r in rows]
        groups = sorted(set(seeds))
        if groups == [-1]:
            raise SplitError("by_installation: the design draws no installation.seed (every "
                             "run is the configured installation); use by_run, or give the "
                             "design installation.seed as a grid key or {integers: [lo, hi]}")
        rng = np.random.default_rng(rule.seed)
        cut = _cut(rng.permutation(len(groups)), rule.fractions, len(groups))
        where = dict(zip(groups, cut))
        out = [where[s] for s in seeds]
    else:
        key = rule.key
        if rows and key not in rows[0]:
            keys = sorted(k for k in rows[0] if "." in k)
            raise SplitError(f"{rule.name}: {key!r} is not a column of the manifest; the "
                             f"design's keys are {', '.join(keys) or 'none'}")
        held = set(rule.values)

        def match(v):
            return any(v == h or (isinstance(v, float) and isinstance(h, float)
                                  and math.isclose(v, h, rel_tol=1e-9)) for h in held)
        out = ["test" if match(r.get(key)) else "train" for r in rows]
        if not any(s == "test" for s in out):
            seen = sorted({r.get(key) for r in rows}, key=str)
            raise SplitError(f"{rule.name}: no run has {key} in {sorted(held, key=str)}; "
                             f"the values are {', '.join(map(str, seen))}")
    _check_installations(rows, out, rule)
    return out


def _check_installations(rows, splits, rule) -> None:
    where: dict[int, str] = {}
    for row, s in zip(rows, splits):
        seed = _installation(row)
        if seed < 0:
            continue
        if where.setdefault(seed, s) != s:
            raise SplitError(f"split rule {rule.name}: installation.seed {seed} would be in "
                             f"{where[seed]} and {s} (run {row['run_id']}); a model would "
                             "meet the bearing it trained on. Hold out whole installations "
                             "(by_installation), or draw one installation per run")
