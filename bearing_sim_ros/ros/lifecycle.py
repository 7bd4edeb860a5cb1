"""Process lifecycle shared by the package's nodes."""

from __future__ import annotations

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

__all__ = ["spin_until_shutdown", "serve", "RCLError"]

RCLError = _rclpy.RCLError


def spin_until_shutdown(node) -> None:
    """Spin ``node`` until Ctrl-C, SIGTERM or an external shutdown; all count as clean.

    A signal that lands while the executor builds its wait set surfaces as
    ``RCLError`` ("context is not valid") rather than ExternalShutdownException;
    once the context is down that is a shutdown, not a failure.
    """
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        if rclpy.ok():
            raise


def serve(node) -> int:
    """Spin ``node`` until shutdown, then close it (sinks finalised), destroy it, shut down."""
    try:
        spin_until_shutdown(node)
    finally:
        node.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
