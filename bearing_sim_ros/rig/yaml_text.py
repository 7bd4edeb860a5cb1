"""One wording for YAML that does not parse, shared by configs, scenarios and designs."""

from __future__ import annotations

import yaml


def malformed(source: str, exc: yaml.YAMLError) -> str:
    """``"<source>: malformed YAML at line L, column C: <problem>"`` (1-based, as editors
    count), without the position where PyYAML gives none, on one line."""
    mark = getattr(exc, "problem_mark", None)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    problem = getattr(exc, "problem", None) or str(exc)
    return f"{source}: malformed YAML{where}: " + " ".join(problem.split())
