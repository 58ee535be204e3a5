"""The paper bench: Table 2 of the paper and the Koren–Borenstein layouts, in-process.

Every method in :data:`PAPER_METHODS` on :data:`PAPER_SCENARIOS` (the three paper arenas and the
Koren–Borenstein layouts), one episode per (scenario, method, seed) (:class:`PaperTask`, run by
:func:`run_paper_task` through :func:`sim.bench.episode.run_episode`).  The paper arenas run in
paper mode (no noise, true pose), so every seed gives the same run and sd = 0; ``noise=True``
switches sensor noise and the Kalman pose on, so that seeds differ.  :func:`paper_rows`
aggregates mean ± sd over seeds and puts the paper's Table 2 (:data:`PAPER_TABLE2`) beside ours;
:func:`write_paper_table` writes ``table.md`` and ``table.json``.

Averages: time, speed, T/T* and L/L* are over the runs that arrived (they are undefined
otherwise); every other metric is over all runs.  sd is the sample standard deviation (0 for one
value).
"""

from __future__ import annotations

import dataclasses as dc
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from sim.bench.episode import run_episode, with_noise
from sim.bench.stats import Stat, stat
from sim.bench.tables import (
    METHOD_LABELS,
    Target,
    md_head,
    md_table,
    md_targets,
    write_table,
)
from sim.recorder import RobotResult, RunResult
from sim.scenario import Scenario

__all__ = [
    "PAPER_ARENAS",
    "PAPER_METHODS",
    "PAPER_METRICS",
    "PAPER_SCENARIOS",
    "PAPER_TABLE2",
    "PaperRow",
    "PaperTask",
    "paper_record",
    "paper_rows",
    "paper_scenario",
    "paper_targets",
    "run_paper_task",
    "write_paper_table",
]

FloatArray = npt.NDArray[np.float64]

# the paper's method (Table 2's PFOA rows), the navigator, and the baselines
PAPER_METHODS: tuple[str, ...] = (
    "pfoa-paper",
    "pfoa",
    "bug",
    "hybrid-astar",
    "hybrid-astar-sensed",
    "apf",
)
PAPER_SCENARIOS: tuple[str, ...] = (
    "paper-arena-1",
    "paper-arena-2",
    "paper-arena-3",
    "kb-u-trap",
    "kb-gap",
    "kb-corridor",
    "kb-long-wall",
)
PAPER_ARENAS: tuple[str, ...] = PAPER_SCENARIOS[:3]


@dataclass(frozen=True)
class PaperRow:
    """One line of the paper's Table 2 (section 3)."""

    time_s: float
    speed_mps: float
    sharp_turns: int
    min_clearance_m: float


PAPER_TABLE2: dict[tuple[str, str], PaperRow] = {
    ("pfoa-paper", "paper-arena-1"): PaperRow(19.0, 0.53, 3, 0.32),
    ("pfoa-paper", "paper-arena-2"): PaperRow(1.8, 0.55, 2, 0.35),
    ("pfoa-paper", "paper-arena-3"): PaperRow(21.0, 0.52, 5, 0.31),
    ("bug", "paper-arena-1"): PaperRow(16.0, 0.58, 4, 0.25),
    ("bug", "paper-arena-2"): PaperRow(22.0, 0.48, 7, 0.24),
    ("bug", "paper-arena-3"): PaperRow(20.5, 0.50, 9, 0.23),
    ("hybrid-astar", "paper-arena-1"): PaperRow(18.0, 0.56, 5, 0.30),
    ("hybrid-astar", "paper-arena-2"): PaperRow(26.5, 0.34, 8, 0.22),
    ("hybrid-astar", "paper-arena-3"): PaperRow(100.0, 0.10, 12, 0.22),
}
"""(method, scenario) → the paper's Table 2 values."""

# the metrics of a paper row: (key, label, digits, only over arrived runs)
PAPER_METRICS: tuple[tuple[str, str, int, bool], ...] = (
    ("success", "success", 2, False),
    ("time_s", "time s", 1, True),
    ("speed_mps", "speed m/s", 2, True),
    ("sharp_turns", "sharp turns", 1, False),
    ("min_clearance_m", "min clear m", 3, False),
    ("collisions", "collisions", 1, False),
    ("mean_cv", "mean CV", 3, False),
    ("path_length_m", "path m", 2, False),
    ("t_over_tstar", "T/T*", 2, True),
    ("l_over_lstar", "L/L*", 2, True),
    ("angle_over_length_radpm", "angle/L rad/m", 2, False),
)


def paper_scenario(name: str, *, noise: bool = False) -> Scenario:
    """A built-in (or a TOML path); ``noise``: sensor noise and the Kalman pose on."""
    from sim.scenarios import load_scenario

    sc = load_scenario(name)
    if noise:
        sc = with_noise(sc)
    return sc


@dataclass(frozen=True)
class PaperTask:
    scenario: str
    method: str
    seed: int
    noise: bool = False
    keep_trajectory: bool = False


def paper_record(result: RunResult, robot: RobotResult | None = None) -> dict[str, Any]:
    """The metrics of one paper episode (its first navigated robot unless ``robot`` is given)."""
    r = robot if robot is not None else result.navigated[0]
    reached = bool(r.reached)
    return {
        "scenario": result.scenario,
        "method": r.planner,
        "seed": result.seed,
        "robot": r.id,
        "success": reached,
        "time_s": r.time_s,
        "speed_mps": r.mean_speed_mps if reached else None,
        "sharp_turns": r.sharp_turns,
        "min_clearance_m": r.min_clearance_m,
        "min_wall_clearance_m": r.min_wall_clearance_m,
        "collisions": r.collisions,
        "mean_cv": r.mean_cv,
        "path_length_m": r.path_length_m,
        "t_over_tstar": r.t_over_tstar,
        "l_over_lstar": r.l_over_lstar,
        "angle_over_length_radpm": r.angle_over_length_radpm,
        "final_distance_m": r.final_distance_m,
        "l_star_m": r.l_star_m,
        "t_star_s": r.t_star_s,
    }


def run_paper_task(task: PaperTask) -> tuple[PaperTask, dict[str, Any], FloatArray | None, float]:
    """One paper episode → (task, record, xy trajectory (T, 2) if kept, wall seconds)."""
    episode = run_episode(paper_scenario(task.scenario, noise=task.noise), task.method, task.seed)
    result = episode.result
    rec = paper_record(result)
    rec["scenario"] = task.scenario
    rec["method"] = task.method
    rec["noise"] = task.noise
    xy = None
    if task.keep_trajectory and result.trajectory is not None:
        i = result.trajectory.robot_ids.index(rec["robot"])
        xy = result.trajectory.state[:, i, 0:2].copy()
    rec["wall_s"] = episode.wall_s
    return task, rec, xy, episode.wall_s


def paper_rows(records: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per (scenario, method), in the order first seen: mean ± sd of every metric, the paper's
    Table 2 values where it has them."""
    groups: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    for r in records:
        groups.setdefault((str(r["scenario"]), str(r["method"])), []).append(r)
    rows = []
    for (scen, meth), recs in groups.items():
        ok = [r for r in recs if r["success"]]
        ours: dict[str, Stat] = {}
        for key, _, _, only_arrived in PAPER_METRICS:
            src = ok if only_arrived else recs
            ours[key] = stat(r.get(key) for r in src)
        paper = PAPER_TABLE2.get((meth, scen))
        rows.append(
            {
                "scenario": scen,
                "method": meth,
                "label": METHOD_LABELS.get(meth, meth),
                "runs": len(recs),
                "arrived": len(ok),
                "seeds": sorted(int(r["seed"]) for r in recs),
                "ours": ours,
                "paper": paper,
            }
        )
    return rows


def paper_targets(rows: Sequence[Mapping[str, Any]]) -> list[Target]:
    """Targets for the paper's method (``pfoa-paper``) on each scenario: reached with 0
    collisions, min clearance ≥ 0.30 m, T/T* ≤ 1.5, and (paper arenas) fewer sharp turns than
    Bug and hybrid A*."""
    by = {(r["scenario"], r["method"]): r for r in rows}
    out: list[Target] = []
    for (scen, meth), r in by.items():
        if meth != "pfoa-paper":
            continue
        o: dict[str, Stat] = r["ours"]
        coll_max = o["collisions"].mean if o["collisions"].n else math.nan
        reached = r["arrived"] == r["runs"]
        out.append(
            Target(
                f"{scen}: reached, 0 collisions",
                reached and coll_max == 0.0,
                f"arrived {r['arrived']}/{r['runs']}, collisions {o['collisions'].fmt(1)}",
            )
        )
        # worst clearance over the seeds
        clear = _min_of(r, "min_clearance_m")
        out.append(
            Target(
                f"{scen}: min clearance ≥ 0.30 m",
                clear is not None and clear >= 0.30,
                f"min over seeds {clear:.3f} m" if clear is not None else "no value",
            )
        )
        tt = o["t_over_tstar"]
        out.append(
            Target(
                f"{scen}: T/T* ≤ 1.5",
                reached and tt.n > 0 and tt.mean <= 1.5,
                f"T/T* {tt.fmt(2)}" if tt.n else "never arrived",
            )
        )
        if scen in PAPER_ARENAS or scen.startswith("kb-"):
            ours_sharp = o["sharp_turns"].mean
            others = []
            ok = True
            for other in ("bug", "hybrid-astar"):
                ro = by.get((scen, other))
                if ro is None:
                    continue
                s = ro["ours"]["sharp_turns"].mean
                others.append(f"{METHOD_LABELS[other]} {s:.1f}")
                ok = ok and ours_sharp < s
            out.append(
                Target(
                    f"{scen}: fewer sharp turns than Bug and hybrid A*",
                    ok and bool(others),
                    f"PFOA {ours_sharp:.1f} vs " + ", ".join(others),
                )
            )
    return out


def _min_of(row: Mapping[str, Any], key: str) -> float | None:
    recs = row.get("_records")
    if recs:
        vals = [r[key] for r in recs if r.get(key) is not None]
        return float(min(vals)) if vals else None
    s: Stat = row["ours"][key]
    if s.n == 0:
        return None
    return s.mean if s.n == 1 else None


def _attach_records(
    rows: list[dict[str, Any]], records: Sequence[Mapping[str, Any]]
) -> list[dict[str, Any]]:
    for row in rows:
        row["_records"] = [
            r for r in records if r["scenario"] == row["scenario"] and r["method"] == row["method"]
        ]
    return rows


def write_paper_table(
    out_dir: str | Path,
    records: Sequence[Mapping[str, Any]],
    *,
    meta: Mapping[str, Any] | None = None,
) -> tuple[Path, Path]:
    """``out_dir/table.md`` and ``out_dir/table.json`` from the episode records."""
    rows = _attach_records(paper_rows(records), records)
    targets = paper_targets(rows)
    meta = dict(meta or {})
    doc = {
        "benchmark": "paper",
        "meta": meta,
        "metrics": [k for k, _, _, _ in PAPER_METRICS],
        "rows": [_json_paper_row(r) for r in rows],
        "targets": [t.to_dict() for t in targets],
        "episodes": [dict(r) for r in records],
    }
    lines = md_head("Paper benchmark (Table 2 and the Koren–Borenstein layouts)", meta)
    lines.append(
        "Mean ± sd over seeds; time, speed, T/T* and L/L* over the runs that arrived. "
        "`paper …` columns: the paper's Table 2."
    )
    lines.append("")
    lines += _md_paper_rows(rows)
    lines += ["", "## Table 2 side by side (ours / paper)", ""]
    lines += _md_side_by_side(rows)
    lines += md_targets(targets)
    return write_table(out_dir, doc, lines)


def _json_paper_row(r: Mapping[str, Any]) -> dict[str, Any]:
    return {
        "scenario": r["scenario"],
        "method": r["method"],
        "label": r["label"],
        "runs": r["runs"],
        "arrived": r["arrived"],
        "seeds": r["seeds"],
        "ours": {k: s.to_dict() for k, s in r["ours"].items()},
        "paper": dc.asdict(r["paper"]) if r["paper"] is not None else None,
    }


def _md_paper_rows(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """Every row: our metrics, then the paper's Table 2 values where it has them."""
    header = ["scenario", "method", "arrived"] + [lab for _, lab, _, _ in PAPER_METRICS[1:]]
    header += ["paper time s", "paper speed", "paper sharp", "paper clear m"]
    body = []
    for r in rows:
        o = r["ours"]
        cells = [r["scenario"], r["label"], f"{r['arrived']}/{r['runs']}"]
        cells += [o[k].fmt(d) for k, _, d, _ in PAPER_METRICS[1:]]
        p: PaperRow | None = r["paper"]
        if p is None:
            cells += ["", "", "", ""]
        else:
            cells += [
                f"{p.time_s:.1f}",
                f"{p.speed_mps:.2f}",
                str(p.sharp_turns),
                f"{p.min_clearance_m:.2f}",
            ]
        body.append(cells)
    return md_table(header, body)


def _md_side_by_side(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """The rows the paper's Table 2 has: ours / the paper's, by method and arena."""
    side = []
    for r in rows:
        p = r["paper"]
        if p is None:
            continue
        o = r["ours"]
        side.append(
            [
                r["label"],
                r["scenario"].rsplit("-", 1)[-1],
                f"{o['time_s'].fmt(1)} / {p.time_s:.1f}",
                f"{o['speed_mps'].fmt(2)} / {p.speed_mps:.2f}",
                f"{o['sharp_turns'].fmt(1)} / {p.sharp_turns}",
                f"{o['min_clearance_m'].fmt(2)} / {p.min_clearance_m:.2f}",
            ]
        )
    side.sort(key=lambda c: (list(METHOD_LABELS.values()).index(c[0]), c[1]))
    return md_table(["method", "arena", "time s", "speed m/s", "sharp turns", "clear m"], side)
