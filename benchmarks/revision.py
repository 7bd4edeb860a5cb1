"""A git worktree of another revision, for benchmarks that compare against it."""

from __future__ import annotations

import contextlib
import subprocess
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@contextlib.contextmanager
def revision_tree(rev: str):
    """Yield (path, short hash) of a detached worktree of ``rev``, removed afterwards."""
    with tempfile.TemporaryDirectory() as tmp:
        other = Path(tmp) / "rev"
        subprocess.run(["git", "worktree", "add", "--detach", "-f", str(other), rev], cwd=ROOT,
                       check=True, capture_output=True)
        try:
            label = subprocess.run(["git", "rev-parse", "--short", rev], cwd=ROOT, check=True,
                                   capture_output=True, text=True).stdout.strip()
            yield other, label
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(other)], cwd=ROOT,
                           capture_output=True)
