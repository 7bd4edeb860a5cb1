"""The rig in rerun: a dashboard a vibration engineer would want.

One :class:`RerunSink` serves the node (parameter ``rerun``) and the CLI
(``--rrd FILE``, ``--rerun serve``). It has four modes:

* ``off``: nothing (tests, headless batch runs);
* ``save``: stream to an ``.rrd`` file;
* ``serve``: start a ``rerun --serve-grpc`` server bound to 127.0.0.1 (the
  SDK's own server binds every interface) and push to it; add a web viewer
  on 127.0.0.1 with ``web_port``;
* ``connect``: push to a running viewer at a URL.

What it shows, on the timeline ``sim_time``:

* ``signals/<b>/{accel,velocity,displacement,force}``: x, y per bearing,
  anti-alias decimated by ``decimation`` (full rate at 1);
* ``orbits/{left,disk,right}``: journal and disk orbits over the last revolutions;
* ``spectrum/right_accel``: envelope spectrum of the right accelerometer (y),
  about once a second, with marker bars at f_R, FTF, BPFO, BPFI and 2xBSF;
* ``shaft/speed`` and ``shaft/target``; ``bearing/<b>``: a 2-D bearing with
  balls, cage and defect (orbits and bearing at 5 Hz of simulation time);
  ``events``: ground-truth events as a text log.

Every batch goes out through ``send_columns`` (one call per entity for
several blocks at once), never one log call per sample. A viewer that is
missing or fails is a warning: the sink switches itself off and the rig goes
on. rerun is imported only when a sink is created.
"""

from __future__ import annotations

import functools
import logging
import math
import socket
from pathlib import Path

import numpy as np

from ..dsp import analysis
from ..physics.kinematics import characteristic_frequencies
from .messages import Decimator
from .rerun_layout import (BEARINGS, ENTITIES, MARKERS, ORBITS, SIGNALS,  # noqa: F401
                           TIMELINE, layout, log_static)
from .rerun_server import RERUN_MODES, RerunServer, ServerError

__all__ = ["RerunSink", "RerunError", "MODES", "ENTITIES"]

log = logging.getLogger("bearing_sim_ros.rerun")

MODES = RERUN_MODES
@functools.lru_cache(maxsize=16)          # batch sizes change only with the config
def _offsets(rows: int, width: int) -> np.ndarray:
    """Row starts of ``rows`` rows of ``width`` values each, for a ComponentColumn."""
    offsets = np.arange(0, rows * width + 1, width, dtype=np.int32)
    offsets.flags.writeable = False          # shared by every batch of that size
    return offsets


class RerunError(RuntimeError):
    """The sink could not be set up (bad mode, target or port)."""


def check_target(url: str, allow_remote: bool = False) -> str:
    """The host of a rerun+http URL; RerunError unless it is loopback or remote is allowed.

    Only literal loopback addresses and ``localhost`` count as loopback: a name
    that merely resolves to 127.0.0.1 today could resolve elsewhere tomorrow.

    >>> check_target("rerun+http://127.0.0.1:9876/proxy")
    '127.0.0.1'
    >>> check_target("rerun+http://10.1.2.3:9876/proxy")
    Traceback (most recent call last):
    ...
    bearing_sim_ros.io.rerun_sink.RerunError: rerun_target = 'rerun+http://10.1.2.3:9876/proxy': host 10.1.2.3 is not loopback; a viewer on another host needs rerun_allow_remote (read-only, set at start)
    """
    import ipaddress
    from urllib.parse import urlparse

    try:
        parsed = urlparse(url.replace("rerun+http", "http", 1))
        host = parsed.hostname or ""
        parsed.port                                     # raises on a bad port
    except ValueError as exc:
        raise RerunError(f"rerun_target = {url!r}: {exc}") from None
    if parsed.scheme not in ("http", "https") or not host:
        raise RerunError(f"rerun_target = {url!r}: expected rerun+http://HOST:PORT/proxy")
    if allow_remote or host == "localhost":
        return host
    try:
        loopback = ipaddress.ip_address(host).is_loopback
    except ValueError:
        loopback = False
    if not loopback:
        raise RerunError(f"rerun_target = {url!r}: host {host} is not loopback; a viewer on "
                         "another host needs rerun_allow_remote (read-only, set at start)")
    return host


def _check_reachable(url: str, timeout: float = 1.0) -> None:
    """Raise RerunError unless something listens at the host:port of a rerun+http URL."""
    from urllib.parse import urlparse

    parsed = urlparse(url.replace("rerun+http", "http", 1).replace("rerun+https", "https", 1))
    host, port = parsed.hostname, parsed.port or 9876
    if not host:
        raise RerunError(f"rerun_target {url!r}: expected rerun+http://HOST:PORT/proxy")
    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except OSError as exc:
        raise RerunError(f"no rerun viewer at {url} ({exc.strerror or exc}); start one with "
                         f"`rerun --port {port}` or use rerun serve") from None


class RerunSink:
    """Logs the rig to rerun.

    Args:
        config: the rig's Config.
        mode: ``save``, ``serve`` or ``connect`` (``off`` is not a sink: make none).
        target: ``.rrd`` path (save) or viewer URL (connect; default
            ``rerun+http://127.0.0.1:9876/proxy``).
        port: gRPC port of the served stream (serve).
        web_port: also serve the web viewer on 127.0.0.1 at this port (serve; 0 = no).
        decimation: keep every n-th sample of the full-rate signals after an
            anti-alias filter (1 = full rate).
        batch: blocks sent per ``send_columns`` call.
        recording_id: ties several processes' data into one recording.
        memory_limit: server buffer for late viewers (serve).
        footer: end a saved ``.rrd`` with rerun's footer, a manifest of every chunk
            (save). The SDK holds that manifest in memory until the file closes,
            2 to 4 MB per 1,000 blocks of the dashboard, so a sink that runs
            unbounded (the live node) passes False; ``rerun rrd optimize`` adds a
            footer afterwards.
        allow_remote: let connect mode reach a viewer that is not on loopback.
    """

    def __init__(self, config, mode: str, target: str = "", *, port: int = 9876,
                 web_port: int = 0, decimation: int = 8, batch: int = 10,
                 recording_id: str | None = None, memory_limit: str = "512MiB",
                 application_id: str = "bearing_sim", allow_remote: bool = False,
                 footer: bool = True):
        if mode not in MODES or mode == "off":
            raise RerunError(f"rerun = {mode!r}: one of save, serve, connect (or off for none)")
        if decimation < 1:
            raise RerunError(f"rerun_decimation = {decimation!r}: must be >= 1")
        if mode == "connect":
            # Cheap checks first: a wrong or silent target fails before any of the
            # Python-heavy set-up below (which competes for the GIL with the rig).
            url = target or f"rerun+http://127.0.0.1:{port}/proxy"
            check_target(url, allow_remote)
            _check_reachable(url)
        import rerun as rr
        import rerun.blueprint as rrb

        self.rr = rr
        self.config = config
        self.mode = mode
        self.fs = config.sampling.rate
        self.decimation = int(decimation)
        self.batch = max(1, int(batch))
        self._server: RerunServer | None = None
        self.url = ""
        self.web_url = ""
        self.path = ""
        self._broken = ""           # why a connected viewer is known to be gone
        self.rec = rr.RecordingStream(application_id, recording_id=recording_id)
        blueprint = layout(rrb)
        if mode == "save":
            if not target:
                raise RerunError("rerun save mode needs a target .rrd path (rerun_target)")
            parent = Path(target).resolve().parent
            if not parent.is_dir():
                raise RerunError(f"cannot write {target!r}: directory {str(parent)!r} does not "
                                 "exist")
            self.path = str(target)
            self.rec.save(self.path, default_blueprint=blueprint, write_footer=footer)
        elif mode == "connect":
            self.url = url
            self.rec.connect_grpc(self.url, default_blueprint=blueprint)
        else:
            self._start_server(port, web_port, memory_limit)
            try:
                self.rec.connect_grpc(self.url, default_blueprint=blueprint)
            except Exception:
                self._server.stop()
                raise
        self._setup_static()
        # One filter over all signals stacked side by side: one call per block, not eight.
        self._channels = [ch for ch, _, _ in SIGNALS.values()]
        self._scales = np.repeat([sc for _, sc, _ in SIGNALS.values()], 2)
        self._decimator = (Decimator(self.fs, self.fs / self.decimation, 2 * len(SIGNALS))
                           if self.decimation > 1 else None)
        self._scalars_descriptor = rr.Scalars.descriptor_scalars()
        self._marked: dict[str, bool] = {}     # bearing -> whether defect marks are shown
        self._pending: list[np.ndarray] = []
        self._pending_t: list[np.ndarray] = []
        self._pending_block_t: list[float] = []
        self._pending_speed: list[float] = []
        self._pending_target: list[float] = []
        self._blocks = 0
        rev_samples = int(3 * self.fs / max(config.speed.initial / (2 * math.pi), 5.0))
        self._orbit_len = max(rev_samples // self.decimation, 16)
        self._orbit = np.full((self._orbit_len, 6), np.nan)       # ring: left, disk, right x/y
        self._orbit_pos = 0
        self._spectrum_buf = np.zeros(int(self.fs))                # ring: 1 s of right accel y
        self._spectrum_pos = 0
        self._spectrum_filled = 0

    # -- set-up -------------------------------------------------------------------------

    def _start_server(self, port: int, web_port: int, memory_limit: str) -> None:
        try:
            self._server = RerunServer(port, web_port, memory_limit)
        except ServerError as exc:
            raise RerunError(str(exc)) from None
        self.url, self.web_url = self._server.url, self._server.web_url

    def _setup_static(self) -> None:
        log_static(self.rr, self.rec, self.config)
        self._target = self.config.speed.initial

    # -- data ---------------------------------------------------------------------------

    @property
    def server_died(self) -> str:
        """Why the served server went away on its own ("" while it serves, or not serving)."""
        return self._server.died if self._server is not None else ""

    def write(self, block, messages=None) -> None:
        """Take one block (messages unused: the sink reads the block itself).

        Raises RerunError once the served server has gone, or a connected viewer
        has gone (checked about once a second of simulated time).
        """
        if self.server_died:
            raise RerunError(self.server_died)
        ch = block.channels
        stacked = np.concatenate([ch[c] for c in self._channels], axis=1)
        if self._decimator is not None:
            idx, stacked = self._decimator.process(block.start, stacked)
            self._pending_t.append(idx / self.fs)
        else:
            self._pending_t.append(block.t)
        self._pending.append(stacked * self._scales)
        self._ring_spectrum(ch["right/accel"][:, 1])
        self._ring_orbits(ch)
        self._blocks += 1
        t_end = block.t0 + block.n / block.sample_rate
        self._pending_block_t.append(t_end)
        self._pending_speed.append(float(ch["shaft/speed"][-1]))
        self._pending_target.append(self._target)
        if self._blocks % self.batch == 0:
            self._flush_series()
        # Periods counted in whole samples, so float roundoff never skips one.
        end = block.start + block.n
        view, spectrum = self.fs // 5, self.fs
        if end // view > block.start // view:
            self.rec.set_time(TIMELINE, duration=t_end)
            self._log_orbits()
            self._log_bearing(block)
        if end // spectrum > block.start // spectrum:
            if self._spectrum_filled >= self.fs:
                self.rec.set_time(TIMELINE, duration=t_end)
                self._log_spectrum(float(ch["shaft/speed"][-1]))
            if self.mode == "connect":
                self._check_connection()

    def _check_connection(self) -> None:
        # The SDK drops a broken connection's data without a word to Python; a flush is
        # where it tells, so one a second finds a viewer that went away.
        try:
            self.rec.flush(timeout_sec=1.0)
        except RuntimeError as exc:
            self._broken = f"the rerun viewer at {self.url} went away ({exc})"
            raise RerunError(self._broken) from None

    def _ring_spectrum(self, x: np.ndarray) -> None:
        n, size = x.size, self._spectrum_buf.size
        idx = (self._spectrum_pos + np.arange(n)) % size
        self._spectrum_buf[idx] = x
        self._spectrum_pos = (self._spectrum_pos + n) % size
        self._spectrum_filled += n

    def _ring_orbits(self, ch) -> None:
        step = self.decimation
        pts = np.concatenate([ch["left/displacement"][::step], ch["disk/displacement"][::step],
                              ch["right/displacement"][::step]], axis=1) * 1e6
        idx = (self._orbit_pos + np.arange(pts.shape[0])) % self._orbit_len
        self._orbit[idx] = pts
        self._orbit_pos = (self._orbit_pos + pts.shape[0]) % self._orbit_len

    def _flush_series(self) -> None:
        if not self._pending_t:
            return
        rr, rec = self.rr, self.rec
        t = [rr.TimeColumn(TIMELINE, duration=np.concatenate(self._pending_t))]  # one for all
        values = np.concatenate(self._pending)
        n = values.shape[0]
        # (entity, sample, x/y), each entity's rows contiguous: one flat batch per entity.
        per_entity = values.T.reshape(len(SIGNALS), 2, n).transpose(0, 2, 1).copy()
        pairs = _offsets(n, 2)
        for k, entity in enumerate(SIGNALS):
            rec.send_columns(entity, indexes=t, columns=[self._scalars(per_entity[k], pairs)])
        tb = [rr.TimeColumn(TIMELINE, duration=np.asarray(self._pending_block_t))]
        ones = _offsets(len(self._pending_speed), 1)
        rec.send_columns("shaft/speed", indexes=tb,
                         columns=[self._scalars(np.asarray(self._pending_speed), ones)])
        rec.send_columns("shaft/target", indexes=tb,
                         columns=[self._scalars(np.asarray(self._pending_target), ones)])
        for buf in (self._pending, self._pending_t, self._pending_block_t, self._pending_speed,
                    self._pending_target):
            buf.clear()

    def _scalars(self, values: np.ndarray, offsets: np.ndarray):
        """A Scalars column of rows ``offsets`` apart from ``values`` (what
        ``Scalars.columns`` builds, without its per-call conversions)."""
        rr = self.rr
        return rr.ComponentColumn(self._scalars_descriptor,
                                  rr.components.ScalarBatch(values.ravel()), offsets=offsets)

    def _log_orbits(self) -> None:
        rr, rec = self.rr, self.rec
        ring = np.roll(self._orbit, -self._orbit_pos, axis=0)     # oldest first
        ring = ring[np.isfinite(ring[:, 0])]
        if ring.shape[0] < 3:
            return
        for k, name in enumerate(ORBITS):
            arr = ring[:, 2 * k:2 * k + 2].copy()
            arr[:, 1] *= -1.0                # rerun's 2-D y axis points down
            # Only the strip changes: colour, label and width were logged once, static.
            rec.log(f"orbits/{name}", rr.LineStrips2D.from_fields(strips=[arr]))

    def _log_bearing(self, block) -> None:
        rr, rec = self.rr, self.rec
        b = self.config.bearing
        r_pitch = b.pitch_diameter * 1e3 / 2
        cage = float(block.channels["cage/angle"][-1])
        shaft = float(block.channels["shaft/angle"][-1])
        th = cage + 2 * np.pi * np.arange(b.ball_count) / b.ball_count
        balls = np.column_stack([r_pitch * np.cos(th), -r_pitch * np.sin(th)])
        faults = self._faults
        for name in BEARINGS:
            rec.log(f"bearing/{name}/balls", rr.Points2D.from_fields(positions=balls))
            marks, labels = [], []
            for f in faults:
                d = f.defect
                if d.bearing != name:
                    continue
                if d.kind == "inner":
                    ang, r = shaft + d.start_angle, (b.pitch_diameter - b.ball_diameter) * 500
                elif d.kind == "outer":
                    ang, r = d.start_angle, (b.pitch_diameter + b.ball_diameter) * 500
                else:
                    ang, r = th[d.ball_index % b.ball_count], r_pitch
                marks.append((r * math.cos(ang), -r * math.sin(ang)))
                labels.append(f"{d.kind} {d.diameter * 1e3:g} mm")
            if marks:
                rec.log(f"bearing/{name}/defect", rr.Points2D(marks, radii=1.2, labels=labels,
                                                              colors=[(214, 39, 40)]))
            elif self._marked.get(name, True):      # once, when the marks go (or at start)
                rec.log(f"bearing/{name}/defect", rr.Clear(recursive=False))
            self._marked[name] = bool(marks)

    def _log_spectrum(self, speed: float) -> None:
        rr, rec = self.rr, self.rec
        b = self.config.bearing
        f = characteristic_frequencies(speed, b.pitch_diameter, b.ball_diameter, b.ball_count,
                                       b.contact_angle)
        last_second = np.roll(self._spectrum_buf, -self._spectrum_pos)   # oldest first
        spec = analysis.envelope_spectrum(last_second, self.fs, pad=2)
        top = max(1000.0, 2.5 * f.two_bsf, 2.5 * f.bpfi)
        freqs, amp = spec.window(0.0, top)
        rec.log("spectrum/right_accel", rr.BarChart(amp, abscissa=freqs, color=(60, 60, 60)))
        height = float(amp.max()) if amp.size else 1.0
        marks = [getattr(f, key) for _, key, _ in MARKERS]
        rec.log("spectrum/markers", rr.BarChart(np.full(len(marks), height), abscissa=marks,
                                                color=(214, 39, 40)))

    # -- events -------------------------------------------------------------------------

    _faults: tuple = ()
    _target: float = math.nan

    def set_truth(self, truth) -> None:
        """Latest ground truth (defect markers, the speed command)."""
        self._faults = truth.faults
        self._target = truth.target_speed

    def on_event(self, event: dict) -> None:
        """A runtime change from the rig (speed command, parameter set)."""
        import json

        rr, rec = self.rr, self.rec
        t = float(event.get("time", "0"))
        rec.set_time(TIMELINE, duration=t)
        if event["kind"] == "speed":
            text = f"t = {t:.3f} s: speed command {float(event['value']):g} rad/s"
            level = "INFO"
        elif event["kind"] == "scenario":
            text = f"t = {t:.3f} s: scenario: {event['text']}"
            level = "WARN" if "fault" in event["text"] else "INFO"
        else:
            changes = json.loads(event.get("changes", "{}"))
            faulty = {k: v for k, v in changes.items() if k.startswith("fault.")}
            level = "WARN" if faulty else "INFO"
            text = f"t = {t:.3f} s: " + ", ".join(f"{k} = {v}" for k, v in changes.items())
        rec.log("events", rr.TextLog(text, level=level))

    def flush(self, timeout: float = 5.0) -> None:
        """Send everything buffered so far; waits at most ``timeout`` s."""
        self._flush_series()
        try:
            self.rec.flush(timeout_sec=timeout)
        except RuntimeError as exc:           # a viewer that went away must not hang the rig
            log.warning("rerun: %s", exc)

    def close(self) -> None:
        """Send what is buffered, finish the file or connection, stop a served server."""
        try:
            if not (self.server_died or self._broken):        # else nothing to flush into
                self.flush(timeout=2.0)
            self.rec.disconnect()
        finally:
            if self._server is not None:
                self._server.stop()
                self._server = None
