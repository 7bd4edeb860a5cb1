"""Where a recording may go: a new or empty directory, under ``record_root`` at runtime."""

from __future__ import annotations

import errno
import os
from pathlib import Path

__all__ = ["RecorderError", "check_record_path", "path_under_root"]


class RecorderError(OSError):
    """The recording cannot be created or written; the message names the path."""

    def __str__(self) -> str:
        return self.strerror if self.strerror else super().__str__()   # no "[Errno N]" prefix


def check_record_path(path) -> None:
    """Raise RecorderError unless ``path`` could become a new bag directory."""
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    if p.exists() and (not p.is_dir() or any(p.iterdir())):
        raise RecorderError(errno.EEXIST, f"cannot record to {str(p)!r}: it exists and is not "
                            "an empty directory (recordings are never overwritten)")
    if not p.exists():
        if not parent.is_dir():
            raise RecorderError(errno.ENOENT, f"cannot record to {str(p)!r}: parent directory "
                                f"{str(parent)!r} does not exist")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise RecorderError(errno.EACCES, f"cannot record to {str(p)!r}: parent directory "
                                f"{str(parent)!r} is not writable")


def path_under_root(path, root) -> Path:
    """``path`` resolved (relative paths are taken inside ``root``), if it stays under ``root``.

    Symbolic links are resolved on both sides, so neither ``..`` nor a link can
    lead out; a target that is itself a link is refused outright.

    Raises:
        RecorderError: naming both paths.
    """
    root_path = Path(root or os.getcwd()).resolve()
    p = Path(path)
    joined = p if p.is_absolute() else root_path / p
    if joined.is_symlink():
        raise RecorderError(errno.EPERM, f"record path {str(path)!r} is a symbolic link; give a "
                            f"new directory under record_root = {str(root_path)!r}")
    resolved = joined.resolve()
    if resolved != root_path and root_path not in resolved.parents:
        raise RecorderError(errno.EPERM, f"record path {str(path)!r} (resolves to "
                            f"{str(resolved)!r}) leaves record_root = {str(root_path)!r}; "
                            "runtime paths must lie under it")
    return resolved
