"""What parameters and defects share: the error type and the allowed words.

Both ``params`` (the config groups) and ``defects`` (the windows the kernel
steps) import from here, so neither has to import the other lazily.
"""

from __future__ import annotations

__all__ = ["ParameterError", "FAULT_TYPES", "BEARINGS", "ANGLE_MODES"]

FAULT_TYPES = ("none", "inner", "outer", "ball")
BEARINGS = ("left", "right")
ANGLE_MODES = ("paper", "geometric")


class ParameterError(ValueError):
    """A parameter value is missing, of the wrong type, or outside its range."""
