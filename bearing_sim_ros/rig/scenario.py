"""Scenarios: timed events over a run.

A scenario file is YAML with a list of events; times are seconds from the
scenario's start (the start of the run, for the node and the CLI alike) and
every value is SI::

    name: run-up with a growing inner-race spall
    events:
      - {at: 0.5, speed: 400.0}                        # set-point, ramped at speed.max_acceleration
      - {at: 3.0, ramp: {to: 150.0, rate: 40.0}}       # set-point with its own ramp rate, rad/s^2
      - {at: 1.0, fault: {type: inner, bearing: right, diameter: 2.0e-4, name: spall}}
      - {at: 2.0, grow: {fault: spall, to: 1.0e-3, over: 6.0, law: exponential}}
      - {at: 4.0, unbalance: 3.0e-5}                   # eccentricity e, m
      - {at: 5.0, load: {x: 0.0, y: -300.0}}           # extra static force on the disk, N
      - {at: 9.0, clear: spall}                        # remove a defect (or: all)

An event takes effect at the first block boundary at or after its time, so a
scenario gives the same run for the same config and seed, however it is
driven. Growth updates the defect diameter at every block boundary while it
lasts: ``linear`` interpolates diameter, ``exponential`` interpolates its
logarithm (constant relative growth rate).

No ROS imports here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import yaml

from ..physics.defects import Defect
from ..physics.params import ParameterError
from .yaml_text import malformed

__all__ = ["Scenario", "ScenarioError", "load_scenario", "loads_scenario", "KINDS"]

KINDS = ("speed", "ramp", "fault", "grow", "clear", "unbalance", "load")
LAWS = ("linear", "exponential")


class ScenarioError(ParameterError):
    """A scenario file is malformed or one of its events is invalid."""


def _number(where: str, value, *, lo=None, hi=None, positive=False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise ScenarioError(f"{where} = {value!r}: expected a number")
    try:
        x = float(value)
    except ValueError:
        raise ScenarioError(f"{where} = {value!r}: expected a number") from None
    if not math.isfinite(x) or (positive and x <= 0) or (lo is not None and x < lo) or \
            (hi is not None and x > hi):
        rng = "> 0" if positive else f"in [{lo}, {hi}]"
        raise ScenarioError(f"{where} = {value!r}: must be finite and {rng}")
    return x


def _keys(where: str, d, allowed, required=()):
    if not isinstance(d, dict):
        raise ScenarioError(f"{where}: expected a mapping with {', '.join(allowed)}")
    for k in d:
        if k not in allowed:
            raise ScenarioError(f"{where}: unknown key {k!r}; allowed: {', '.join(allowed)}")
    for k in required:
        if k not in d:
            raise ScenarioError(f"{where}: missing {k!r}")


@dataclass(frozen=True)
class Event:
    """One scenario event: ``kind`` with its parsed data, at ``at`` seconds."""

    at: float
    kind: str
    data: dict
    index: int     # position in the file, for messages and stable ordering


def _parse_event(i: int, raw) -> Event:
    where = f"events[{i}]"
    if not isinstance(raw, dict) or "at" not in raw:
        raise ScenarioError(f"{where}: expected a mapping with 'at' and one of "
                            f"{', '.join(KINDS)}")
    at = _number(f"{where}.at", raw["at"], lo=0.0, hi=1e7)
    kinds = [k for k in raw if k != "at"]
    if len(kinds) != 1 or kinds[0] not in KINDS:
        raise ScenarioError(f"{where}: expected exactly one of {', '.join(KINDS)} beside 'at', "
                            f"got {', '.join(kinds) or 'nothing'}")
    kind, value = kinds[0], raw[kinds[0]]
    w = f"{where}.{kind}"
    if kind == "speed":
        data = {"to": _number(w, value, lo=0.0, hi=1e5)}
    elif kind == "ramp":
        _keys(w, value, ("to", "rate"), ("to", "rate"))
        data = {"to": _number(f"{w}.to", value["to"], lo=0.0, hi=1e5),
                "rate": _number(f"{w}.rate", value["rate"], positive=True)}
    elif kind == "fault":
        _keys(w, value, ("type", "bearing", "diameter", "depth", "angle", "mode", "ball", "name"),
              ("type", "bearing", "diameter"))
        try:
            defect = Defect(kind=value["type"], bearing=value["bearing"],
                            diameter=_number(f"{w}.diameter", value["diameter"], positive=True),
                            depth=_number(f"{w}.depth", value.get("depth", 1e-3), positive=True),
                            angle_mode=value.get("mode", "geometric"),
                            start_angle=_number(f"{w}.angle", value.get(
                                "angle", 3 * math.pi / 2 if value["type"] == "outer" else 0.0),
                                lo=-2 * math.pi, hi=2 * math.pi),
                            ball_index=int(value.get("ball", 0)))
        except ScenarioError:
            raise
        except (ParameterError, ValueError, TypeError) as exc:
            raise ScenarioError(f"{w}: {exc}") from None
        data = {"defect": defect, "name": str(value.get("name", f"fault{i}"))}
    elif kind == "grow":
        _keys(w, value, ("fault", "to", "over", "law"), ("fault", "to", "over"))
        law = value.get("law", "linear")
        if law not in LAWS:
            raise ScenarioError(f"{w}.law = {law!r}: one of {', '.join(LAWS)}")
        data = {"fault": value["fault"], "to": _number(f"{w}.to", value["to"], positive=True),
                "over": _number(f"{w}.over", value["over"], positive=True), "law": law}
    elif kind == "clear":
        data = {"fault": value}
    elif kind == "unbalance":
        data = {"e": _number(w, value, lo=0.0, hi=1e-3)}
    else:  # load
        _keys(w, value, ("x", "y"))
        data = {"x": _number(f"{w}.x", value.get("x", 0.0), lo=-1e5, hi=1e5),
                "y": _number(f"{w}.y", value.get("y", 0.0), lo=-1e5, hi=1e5)}
    return Event(at, kind, data, i)


@dataclass
class _Growth:
    name: str
    d0: float
    d1: float
    t0: float
    over: float
    law: str

    def diameter(self, t: float) -> float:
        x = min(max((t - self.t0) / self.over, 0.0), 1.0)
        if self.law == "linear":
            return self.d0 + (self.d1 - self.d0) * x
        return self.d0 * (self.d1 / self.d0) ** x

    def done(self, t: float) -> bool:
        return t >= self.t0 + self.over


@dataclass
class Scenario:
    """Parsed events, and the state of one run through them."""

    events: list[Event]
    name: str = ""
    text: str = ""                      # the source, kept for recordings
    _next: int = 0
    _start: int | None = None           # sample at which the scenario started
    _names: dict = field(default_factory=dict)     # name -> defect identity
    _growths: list = field(default_factory=list)

    def __post_init__(self):
        self.events = sorted(self.events, key=lambda e: (e.at, e.index))

    @property
    def duration(self) -> float:
        """Time of the last event or end of the last growth (s)."""
        ends = [e.at + (e.data["over"] if e.kind == "grow" else 0.0) for e in self.events]
        return max(ends, default=0.0)

    def length(self, initial_speed: float, max_acceleration: float) -> float:
        """When everything the scenario starts is over: events, growths and ramps (s).

        A ``speed`` set-point ramps at the config's ``max_acceleration``
        (rad/s^2), a ``ramp`` at its own rate, each from the speed the events
        before it left (starting at ``initial_speed``, rad/s).
        """
        speed, end = initial_speed, self.duration
        for e in self.events:
            if e.kind == "speed":
                to, rate = e.data["to"], max_acceleration
            elif e.kind == "ramp":
                to, rate = e.data["to"], e.data["rate"]
            else:
                continue
            end = max(end, e.at + abs(to - speed) / rate)
            speed = to
        return end

    def apply(self, rig) -> list[str]:
        """Apply everything due at the rig's next block; returns what was done, as text."""
        session = rig.session
        if self._start is None:
            self._start = session.sample
            for f in session.faults:              # faults from the config keep their kinds
                self._names.setdefault(f"{f.defect.kind}_{f.defect.bearing}",
                                       _identity(f.defect))
        t = (session.sample - self._start) / session.sample_rate
        done = []
        while self._next < len(self.events) and \
                self._start + round(self.events[self._next].at * session.sample_rate) \
                <= session.sample:
            event = self.events[self._next]
            self._next += 1
            done.append(self._apply(rig, event, t))
        faults = list(session.faults)
        changed = False
        for g in list(self._growths):
            ident = self._names.get(g.name)
            for i, f in enumerate(faults):
                if _identity(f.defect) == ident:
                    faults[i] = replace(f, defect=replace(f.defect, diameter=g.diameter(t)))
                    changed = True
            if g.done(t):
                self._growths.remove(g)
        if changed:
            session.set_faults([f.defect for f in faults])
        session.growing = {self._names[g.name] for g in self._growths if g.name in self._names}
        return done

    def _apply(self, rig, event: Event, t: float) -> str:
        session, d = rig.session, event.data
        where = f"scenario event {event.index} (at {event.at:g} s)"
        try:
            if event.kind == "speed":
                session.set_speed(d["to"])
                return f"speed set-point {d['to']:g} rad/s"
            if event.kind == "ramp":
                session.set_max_acceleration(d["rate"])
                session.set_speed(d["to"])
                return f"ramp to {d['to']:g} rad/s at {d['rate']:g} rad/s^2"
            if event.kind == "fault":
                defect = d["defect"]
                self._names[d["name"]] = _identity(defect)
                kept = [f.defect for f in session.faults
                        if _identity(f.defect) != _identity(defect)]
                session.set_faults(kept + [defect])
                return (f"fault onset: {defect.kind} {defect.diameter * 1e3:g} mm on the "
                        f"{defect.bearing} bearing ({d['name']})")
            if event.kind == "grow":
                name = self._resolve(d["fault"], session, where)
                current = next(f.defect for f in session.faults
                               if _identity(f.defect) == self._names[name])
                self._growths = [g for g in self._growths if g.name != name]
                self._growths.append(_Growth(name, current.diameter, d["to"], t, d["over"],
                                             d["law"]))
                return (f"growth of {name}: {current.diameter * 1e3:g} -> {d['to'] * 1e3:g} mm "
                        f"over {d['over']:g} s ({d['law']})")
            if event.kind == "clear":
                if d["fault"] == "all":
                    session.set_faults([])
                    self._growths.clear()
                    return "all faults cleared"
                name = self._resolve(d["fault"], session, where)
                ident = self._names[name]
                session.set_faults([f.defect for f in session.faults
                                    if _identity(f.defect) != ident])
                self._growths = [g for g in self._growths if g.name != name]
                return f"fault {name} cleared"
            if event.kind == "unbalance":
                session.set_eccentricity(d["e"])
                return f"unbalance e = {d['e']:g} m"
            session.set_load(d["x"], d["y"])
            return f"disk load ({d['x']:g}, {d['y']:g}) N"
        except ScenarioError:
            raise
        except (ParameterError, ValueError) as exc:
            raise ScenarioError(f"{where}: {exc}") from None

    def _resolve(self, ref, session, where) -> str:
        """A fault reference (name, or index into the current faults) -> its name."""
        if isinstance(ref, int) and not isinstance(ref, bool):
            if not 0 <= ref < len(session.faults):
                raise ScenarioError(f"{where}: fault {ref} does not exist (the rig has "
                                    f"{len(session.faults)})")
            ident = _identity(session.faults[ref].defect)
            for name, i in self._names.items():
                if i == ident:
                    return name
            name = f"fault{ref}"
            self._names[name] = ident
            return name
        if ref not in self._names or not any(_identity(f.defect) == self._names[ref]
                                             for f in session.faults):
            raise ScenarioError(f"{where}: no fault named {ref!r} in the rig (known: "
                                f"{', '.join(self._names) or 'none'})")
        return ref


def _identity(defect: Defect):
    return (defect.kind, defect.bearing, defect.ball_index if defect.kind == "ball" else None)


def loads_scenario(text: str, source: str = "<scenario>") -> Scenario:
    """Parse scenario YAML text (raises ScenarioError naming the problem)."""
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ScenarioError(malformed(source, exc)) from None
    if isinstance(doc, dict) and "scenario" in doc and len(doc) == 1:
        doc = doc["scenario"]
    if not isinstance(doc, dict) or not isinstance(doc.get("events"), list):
        raise ScenarioError(f"{source}: expected a mapping with an 'events' list")
    for k in doc:
        if k not in ("name", "events"):
            raise ScenarioError(f"{source}: unknown key {k!r}; a scenario has name and events")
    try:
        events = [_parse_event(i, e) for i, e in enumerate(doc["events"])]
    except ScenarioError as exc:
        raise ScenarioError(f"{source}: {exc}") from None
    return Scenario(events, name=str(doc.get("name", "")), text=text)


def load_scenario(path) -> Scenario:
    """Read and parse a scenario file."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise ScenarioError(f"cannot read scenario {str(p)!r}: {exc.strerror}") from None
    return loads_scenario(text, source=str(p))
