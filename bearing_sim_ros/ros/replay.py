"""``bag_replay``: republish a recording where rosbag2 is not installed.

    ros2 run bearing_sim_ros bag_replay DIR [--rate R] [--clock] [--loop] [--topics T ...]

Messages go out on their recorded topics with their recorded types and QoS,
as the recorded CDR bytes (no decoding), at the pace of their log times
(simulation time) divided by ``--rate``. A diagnosis node cannot tell the
difference from the live rig. ``--clock`` publishes ``/clock`` from the
log times, so consumers can run with ``use_sim_time``.
"""

from __future__ import annotations

import argparse
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from ..io.bag import BagError, Pacer, open_bag
from ..io.ros_types import TRANSIENT_LOCAL_TOPICS
from .convert import MSG_CLASSES
from .lifecycle import construct, context_down, finished, init, stopping, watch_teardown

__all__ = ["main", "Replayer"]


class Replayer(Node):
    """Publishes the messages of a bag in recorded time."""

    def __init__(self, bag, *, rate: float = 1.0, clock: bool = False, topics=None,
                 depth: int = 10, **kwargs):
        super().__init__("bag_replay", **kwargs)
        self.bag = bag
        self.rate = rate
        self.clock = clock
        self.topics = set(topics) if topics else None
        qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST, depth=depth)
        self._qos = qos
        self._pubs = {}
        self._clock_pub = self.create_publisher(Clock, "/clock", qos) if clock else None
        self.published = 0
        self.pacer = Pacer()
        # Every publisher exists before playback, so subscribers discover them in time.
        for topic, kind in bag.topics().items():
            if (self.topics is None or topic in self.topics) and not (clock and topic == "/clock"):
                self._publisher(topic, kind)

    def _publisher(self, topic: str, kind: str):
        pub = self._pubs.get(topic)
        if pub is None:
            cls = MSG_CLASSES.get(kind)
            if cls is None:
                self.get_logger().warning(f"{topic}: type {kind} unknown here; skipped")
                self._pubs[topic] = False
                return False
            qos = self._qos
            if topic in TRANSIENT_LOCAL_TOPICS:      # latched as recorded (the frames)
                qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                                 history=HistoryPolicy.KEEP_LAST, depth=1,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
            pub = self._pubs[topic] = self.create_publisher(cls, topic, qos)
        return pub

    def play_once(self, ok=rclpy.ok) -> bool:
        """One pass through the bag; False if interrupted.

        A message whose log time is damaged (see :class:`Pacer`) is sent at once
        and never waited for; the count goes to :attr:`pacer`.
        """
        start_wall = None
        first = None
        last_clock = None
        self.pacer = Pacer(self.bag.time_range())
        for m in self.bag.messages(self.topics):
            if self.clock and m.topic == "/clock":
                continue            # our own /clock replaces the recorded one
            on_time = self.pacer.good(m)
            if on_time and first is None:
                first, start_wall = m.log_time, time.monotonic()
            due = start_wall + (m.log_time - first) * 1e-9 / self.rate if on_time else 0.0
            while True:
                if not ok():
                    return False
                wait = due - time.monotonic()
                if wait <= 0:
                    break
                time.sleep(min(wait, 0.05))
            try:
                if self._clock_pub is not None and on_time and m.log_time != last_clock:
                    msg = Clock()
                    msg.clock.sec, msg.clock.nanosec = divmod(m.log_time, 1_000_000_000)
                    self._clock_pub.publish(msg)
                    last_clock = m.log_time
                pub = self._publisher(m.topic, m.type)
                if pub:
                    pub.publish(m.data)
            except Exception:  # noqa: BLE001 - the context went down between ok() and here
                if context_down(self):
                    return False
                raise
                self.published += 1
        return True


def main(args=None) -> int:
    """Console script ``bag_replay``."""
    argv = sys.argv[1:] if args is None else list(args)
    ros_args = []
    if "--ros-args" in argv:
        i = argv.index("--ros-args")
        argv, ros_args = argv[:i], argv[i:]
    parser = argparse.ArgumentParser(prog="bag_replay", description=__doc__.splitlines()[0])
    parser.add_argument("bag", metavar="DIR", help="rosbag2 directory or .mcap file")
    parser.add_argument("--rate", type=float, default=1.0, help="playback speed factor")
    parser.add_argument("--clock", action="store_true", help="publish /clock from log times")
    parser.add_argument("--loop", action="store_true", help="start again at the end")
    parser.add_argument("--topics", nargs="+", metavar="T", help="only these topics")
    parser.add_argument("--delay", type=float, default=0.5, metavar="S",
                        help="wait this long for subscribers before playing (s)")
    opts = parser.parse_args(argv)
    if not (opts.rate > 0 and opts.rate < 1e6):
        print(f"bag_replay: error: --rate {opts.rate!r}: must be > 0", file=sys.stderr)
        return 2
    try:
        bag = open_bag(opts.bag)
    except BagError as exc:
        print(f"bag_replay: error: {exc}", file=sys.stderr)
        return 2
    warning = bag.quick_check()
    if warning:
        print(f"bag_replay: warning: the recording was cut: {warning}; replaying what is "
              "intact", file=sys.stderr)
    init("bag_replay", ["bag_replay", *ros_args])
    node = construct(Replayer, bag, rate=opts.rate, clock=opts.clock, topics=opts.topics)
    if node is None:                  # stopped while starting
        rclpy.try_shutdown()
        finished()
        return 0
    code = 0
    try:
        start = time.monotonic()
        while time.monotonic() - start < opts.delay and not stopping():
            time.sleep(min(0.05, max(opts.delay - (time.monotonic() - start), 0.0)))
        while not stopping():
            done = node.play_once(ok=lambda: rclpy.ok() and not stopping())
            if not done or not opts.loop:
                break
        if bag.cut and not warning:
            print(f"bag_replay: warning: the recording was cut: {bag.cut}", file=sys.stderr)
        for line in bag.damage:
            print(f"bag_replay: warning: {line}", file=sys.stderr)
        if node.pacer.report():
            print(f"bag_replay: warning: {node.pacer.report()}", file=sys.stderr)
        node.get_logger().info(f"replayed {node.published} messages from {opts.bag}")
    except BagError as exc:
        print(f"bag_replay: error: {exc}", file=sys.stderr)
        code = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        watch_teardown()
        node.destroy_node()
        rclpy.try_shutdown()
        finished()
    return code


if __name__ == "__main__":
    sys.exit(main())
