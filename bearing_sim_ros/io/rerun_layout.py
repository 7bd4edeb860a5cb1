"""The dashboard's shape: its entities, its blueprint, and what is logged once.

:class:`~bearing_sim_ros.io.rerun_sink.RerunSink` sends the data; this module
says where it goes and how it is laid out, so the layout can be read (and
changed) without the sink's batching around it.
"""

from __future__ import annotations

import numpy as np

__all__ = ["layout", "log_static", "SIGNALS", "ENTITIES", "TIMELINE", "BEARINGS"]

BEARINGS = ("left", "right")
TIMELINE = "sim_time"

# entity -> (channel, display scale, unit)
SIGNALS = {
    f"signals/{b}/{kind}": (f"{b}/{ch}", scale, unit)
    for b in BEARINGS
    for kind, ch, scale, unit in (("accel", "accel", 1.0, "m/s²"),
                                  ("velocity", "velocity", 1e3, "mm/s"),
                                  ("displacement", "displacement", 1e6, "µm"),
                                  ("force", "force", 1.0, "N"))
}
ENTITIES = (list(SIGNALS) + ["orbits/left", "orbits/disk", "orbits/right",
                             "spectrum/right_accel", "spectrum/markers", "shaft/speed",
                             "shaft/target", "bearing/right", "bearing/left", "events"])
MARKERS = (("f_R", "shaft", (46, 160, 67)), ("FTF", "ftf", (148, 103, 189)),
           ("BPFO", "bpfo", (31, 119, 180)), ("BPFI", "bpfi", (214, 39, 40)),
           ("2xBSF", "two_bsf", (255, 127, 14)))
XY_COLORS = [(31, 119, 180), (255, 127, 14)]
ORBITS = {"left": (31, 119, 180), "disk": (44, 160, 44), "right": (214, 39, 40)}


def layout(rrb):
    """Dashboard layout: signals, orbits and bearing, spectrum, speed, events."""
    def window(seconds):
        # Follow the time cursor, so a long live run does not squeeze into a smear.
        return rrb.VisibleTimeRange(
            TIMELINE, start=rrb.TimeRangeBoundary.cursor_relative(seconds=-seconds),
            end=rrb.TimeRangeBoundary.cursor_relative())

    def series(kind, title):
        return rrb.Horizontal(*[rrb.TimeSeriesView(origin=f"signals/{b}/{kind}",
                                                   name=f"{b} {title}",
                                                   time_ranges=window(0.5))
                                for b in BEARINGS])
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                series("accel", "acceleration (m/s²)"),
                series("velocity", "velocity (mm/s)"),
                series("displacement", "displacement (µm)"),
                series("force", "bearing force (N)"),
                row_shares=[1, 1, 1, 1],
            ),
            rrb.Vertical(
                rrb.BarChartView(origin="spectrum", name="envelope spectrum, right accel y"),
                rrb.Horizontal(
                    rrb.Spatial2DView(origin="orbits", name="orbits (µm)"),
                    rrb.Spatial2DView(origin="bearing/right", name="right bearing"),
                ),
                rrb.TimeSeriesView(origin="shaft", name="shaft speed (rad/s)",
                                   time_ranges=window(30.0)),
                rrb.TextLogView(origin="events", name="ground-truth events"),
                row_shares=[1.3, 1.3, 0.7, 0.7],
            ),
            column_shares=[1.2, 1.0],
        ),
        collapse_panels=True,
    )


def log_static(rr, rec, config) -> None:
    """What is logged once, static: series styles, the bearings' rings, balls and cage,
    the orbits' styles, and the first event."""
    for entity, (_, _, unit) in SIGNALS.items():
        rec.log(entity, rr.SeriesLines(names=[f"x ({unit})", f"y ({unit})"],
                                       colors=XY_COLORS), static=True)
    rec.log("shaft/speed", rr.SeriesLines(names=["speed (rad/s)"], colors=[(40, 40, 40)]),
            static=True)
    rec.log("shaft/target", rr.SeriesLines(names=["command (rad/s)"],
                                           colors=[(214, 39, 40)]), static=True)
    b = config.bearing
    d_o = (b.pitch_diameter + b.ball_diameter) * 1e3 / 2      # mm, raceway radii
    d_i = (b.pitch_diameter - b.ball_diameter) * 1e3 / 2
    ring = np.linspace(0, 2 * np.pi, 97)
    r_pitch = b.pitch_diameter * 1e3 / 2
    for name in BEARINGS:
        rec.log(f"bearing/{name}/rings", rr.LineStrips2D(
            [np.column_stack([r * np.cos(ring), -r * np.sin(ring)]) for r in (d_o, d_i)],
            colors=[(90, 90, 90), (90, 90, 90)], radii=0.08), static=True)
        rec.log(f"bearing/{name}/balls", rr.Points2D.from_fields(
            radii=[b.ball_diameter * 1e3 / 2], colors=[(170, 170, 200)]), static=True)
        # The cage is a circle at the pitch radius whatever its angle: the balls show
        # where it is, so it is drawn once rather than five times a second.
        rec.log(f"bearing/{name}/cage", rr.LineStrips2D(
            [np.column_stack([r_pitch * np.cos(ring), -r_pitch * np.sin(ring)])],
            colors=[(200, 170, 90)], radii=0.05), static=True)
    for name, color in ORBITS.items():
        rec.log(f"orbits/{name}", rr.LineStrips2D.from_fields(
            colors=[color], labels=[name], radii=[0.05]), static=True)
    rec.set_time(TIMELINE, duration=0.0)
    fault = config.fault
    text = ("rig started: healthy" if fault.type == "none" else
            f"rig started: {fault.type} fault {fault.diameter * 1e3:g} mm on the "
            f"{fault.bearing} bearing")
    rec.log("events", rr.TextLog(text, level="WARN" if fault.type != "none" else "INFO"))
