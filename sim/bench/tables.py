"""What a bench writes: ``table.md`` and ``table.json``, from rows a bench has aggregated.

- ``write_table(out_dir, doc, lines) -> (md_path, json_path)``: ``out_dir/table.json`` (``doc``,
  strict JSON: nan/inf as null, numpy scalars as numbers, :class:`~sim.bench.stats.Stat` as its
  dict) and ``out_dir/table.md`` (``lines``).
- The markdown pieces: ``md_head(title, meta)`` (title and the run's meta as a bullet list),
  ``md_table(header, body)`` (a pipe table), ``md_targets(targets)`` (a bench's targets, each
  a :class:`Target`: name, met, what was measured).
- ``json_row(row)``: a row dict with its :class:`Stat` values as dicts.
- ``METHOD_LABELS``: the planner names as the tables print them.
- ``git_commit()``: the commit a table was measured on, for its meta.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sim.bench.stats import Stat

__all__ = [
    "METHOD_LABELS",
    "Target",
    "git_commit",
    "json_row",
    "md_head",
    "md_table",
    "md_targets",
    "write_table",
]

METHOD_LABELS: dict[str, str] = {
    "pfoa": "PFOA",
    "pfoa-paper": "PFOA (paper)",
    "pfoa-route": "PFOA navigator (pfoa-route)",
    "bug": "Bug",
    "hybrid-astar": "Hybrid A*",
    "hybrid-astar-sensed": "Hybrid A* (sensed)",
    "apf": "Potential field",
}


@dataclass(frozen=True)
class Target:
    """One target a bench checks: its name, whether it is met, and what was measured."""

    name: str
    met: bool
    detail: str

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "met": self.met, "detail": self.detail}


def md_table(header: Sequence[str], body: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |"]
    lines.append("|" + "|".join("---" for _ in header) + "|")
    lines += ["| " + " | ".join(row) + " |" for row in body]
    return lines


def md_head(title: str, meta: Mapping[str, Any]) -> list[str]:
    """A table.md's title and its run's meta as a bullet list."""
    lines = [f"# {title}", ""]
    if meta:
        lines += [f"- {k}: `{v}`" for k, v in meta.items()]
        lines.append("")
    return lines


def md_targets(targets: Sequence[Target], title: str = "Targets") -> list[str]:
    rows = [[t.name, "yes" if t.met else "**no**", t.detail] for t in targets]
    return ["", f"## {title}", "", *md_table(["target", "met", "measured"], rows)]


def json_row(row: Mapping[str, Any]) -> dict[str, Any]:
    """``row`` with every :class:`Stat` value as its dict."""
    return {k: (v.to_dict() if isinstance(v, Stat) else v) for k, v in row.items()}


def write_table(
    out_dir: str | Path, doc: Mapping[str, Any], lines: Sequence[str]
) -> tuple[Path, Path]:
    """``out_dir/table.md`` (``lines``) and ``out_dir/table.json`` (``doc``, strict JSON)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    jpath = out / "table.json"
    jpath.write_text(json.dumps(doc, indent=2, allow_nan=False, default=_json_default) + "\n")
    mpath = out / "table.md"
    mpath.write_text("\n".join(lines) + "\n")
    return mpath, jpath


def _json_default(o: Any) -> Any:
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        f = float(o)
        return f if math.isfinite(f) else None
    if isinstance(o, Stat):
        return o.to_dict()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def git_commit(repo: str | Path | None = None) -> str:
    """The checkout's HEAD commit; ``$PFOA_SOCCER_COMMIT`` when set (a run from an exported
    snapshot of a commit), "unknown" outside git."""
    env = os.environ.get("PFOA_SOCCER_COMMIT")
    if env:
        return env
    root = Path(repo) if repo is not None else Path(__file__).resolve().parents[2]
    try:
        out = subprocess.run(
            ["git", "rev-parse", "--short=10", "HEAD"],
            cwd=root,
            capture_output=True,
            text=True,
            check=True,
            timeout=10,
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() or "unknown"
