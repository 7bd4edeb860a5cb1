"""Top-level (ungrouped) rig settings: streaming, pacing and sinks.

They live beside the physics groups in the same YAML so that one file drives
both the node and the CLI; the CLI ignores the ones that only make sense live.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..physics.params import Validated, spec

__all__ = ["RigParams", "RERUN_MODES", "COMPRESSIONS"]

from ..io.rerun_server import RERUN_MODES
COMPRESSIONS = ("zstd", "lz4", "none")


@dataclass(frozen=True)
class RigParams(Validated):
    """Settings of the live node and its sinks."""

    GROUP = ""
    imu_rate: float = spec(200.0, "Hz", "sensor_msgs/Imu rate per bearing (0 = off)", ge=0,
                           le=5000)
    publish_clock: bool = spec(False, "", "publish simulation time on /clock")
    real_time_factor: float = spec(1.0, "", "simulated seconds per wall second "
                                   "(0 = as fast as possible)", ge=0, le=1000)
    record_path: str = spec("", "", "record every topic to this new rosbag2 directory "
                            "('' = off; settable at runtime to start or stop, then only under "
                            "record_root)")
    record_root: str = spec("", "", "read-only: the directory a record_path or rerun save target "
                            "set at runtime must lie under ('' = the node's working directory "
                            "at start)")
    record_min_free_bytes: int = spec(256 * 2**20, "B", "read-only: recording stops cleanly, as "
                                      "on a full disk, when its disk has less free space (0 = "
                                      "never)", ge=0, le=2**62)
    record_max_bytes: int = spec(1 << 30, "B", "start a new .mcap file after this size (0 = "
                                 "never: an open file's index then holds about 1 kB of memory "
                                 "per chunk, some 15 MB an hour at 48 kHz)", ge=0, le=2**62)
    record_max_duration: float = spec(0.0, "s", "start a new .mcap file after this span of "
                                      "simulation time (0 = never)", ge=0, le=1e7)
    record_compression: str = spec("none", "", "MCAP chunk compression (zstd saves about 7 % "
                                   "on these float signals, at about a third of the speed)",
                                   choices=COMPRESSIONS)
    record_chunk_size: int = spec(1048576, "B", "MCAP chunk size: at most this much is lost "
                                  "if the process is killed", ge=4096, le=1 << 30)
    markers: bool = spec(False, "", "publish visualization_msgs/MarkerArray on ~/markers at "
                         "about 5 Hz (shaft, disk, rings, balls, defects, journal orbits) and "
                         "record it")
    scenario: str = spec("", "", "scenario file of timed events, run from t = 0 ('' = none)")
    rerun: str = spec("off", "", "rerun dashboard: off, save (to rerun_target .rrd), serve "
                      "(on 127.0.0.1:rerun_port), connect (to the viewer at rerun_target)",
                      choices=RERUN_MODES)
    rerun_target: str = spec("", "", "save: .rrd path; connect: viewer URL "
                             "(default rerun+http://127.0.0.1:<rerun_port>/proxy; loopback only "
                             "unless rerun_allow_remote)")
    rerun_allow_remote: bool = spec(False, "", "read-only: let rerun connect reach a viewer on "
                                    "another host")
    rerun_port: int = spec(9876, "", "gRPC port on 127.0.0.1 for rerun serve/connect",
                           ge=1, le=65535)
    rerun_web_port: int = spec(0, "", "serve also a web viewer on 127.0.0.1 at this port "
                               "(0 = none)", ge=0, le=65535)
    rerun_decimation: int = spec(8, "", "send every n-th full-rate sample to rerun, after an "
                                 "anti-alias filter (1 = full rate)", ge=1, le=1000)
