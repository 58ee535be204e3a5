"""The generalization benchmark: every method on many generated layouts (``sim.layouts``).

In the spirit of BARN (Perille et al., "Benchmarking Metric Ground Navigation", 2020: 300
generated environments scored by success and traversal time), but with this project's layout
families and metrics.  One task is one layout: it is generated in the worker from (seed, family,
index) — the same layout for every method and for noise off and on — and every method runs it
once (world seed = layout index), sharing the layout's visibility graph for L*.

Per episode (:func:`episode_record`): arrival within the layout's time limit, contacts (contact
begins with anything), the minimum clearance (robot surface to the nearest obstacle *or* arena
wall), T/T* (T* = L*/v_max, L* from :func:`sim.recorder.scenario_graph` as in every benchmark),
sharp turns, and the time stuck (:func:`sim.metrics.stuck_time_s`: less than 0.10 m of net
progress over 2 s, before arrival).

Per (family, method) and over all families (:func:`generalize_rows`): success with its Wilson
95 % interval; contacts per run and the share of runs with any; min clearance median and 5th
percentile over all runs; T/T* median and 90th percentile over the runs that arrived; sharp
turns and time stuck per run (mean).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from sim import metrics as m
from sim.bench.stats import wilson_interval
from sim.bench.tables import METHOD_LABELS, md_head, md_table, write_table
from sim.layouts import FAMILIES, LayoutParams, generate_layout_and_graph
from sim.loop import Frame, StopRule

__all__ = [
    "EXCLUDED_METHODS",
    "FIGURE_LAYOUTS",
    "OPT_IN_METHODS",
    "EarlyEnd",
    "GeneralizeTask",
    "complete_layouts",
    "default_methods",
    "episode_record",
    "generalize_rows",
    "run_generalize_task",
    "write_generalize_table",
]

FloatArray = npt.NDArray[np.float64]

# planners that are handed the scene's map: not a test of finding the way in an unseen layout
EXCLUDED_METHODS: frozenset[str] = frozenset({"hybrid-astar"})
# opt-in only (``--methods``): ``pfoa-route``, another name of the navigator ``pfoa``
OPT_IN_METHODS: frozenset[str] = frozenset({"pfoa-route"})
FIGURE_LAYOUTS = 6  # layouts 0..5 of each family keep their paths for the figures
_PATH_STRIDE = 4  # every 4th control tick of a kept path


def default_methods() -> tuple[str, ...]:
    """Every registered planner that navigates on its own sensors alone, less the opt-in ones."""
    from pfoa.registry import planner_names

    skip = EXCLUDED_METHODS | OPT_IN_METHODS
    return tuple(n for n in planner_names() if n not in skip)


class EarlyEnd(StopRule):
    """Ends an episode before its time limit when it can no longer succeed or is stuck — the
    same rule for every method, read from the true state only.

    * **out of time**: the goal is farther (centre, less the arrival tolerance) than the robot
      can cover at its top speed in the time left — it cannot arrive, whatever it does;
    * **stuck**: the robot has not left a disc of ``stuck_radius_m`` round where it is now for
      the last ``stuck_window_s`` (parked at a mouth, or jittering in place).

    An episode ended early is a failure, as at its time limit; its metrics (clearance, sharp
    turns, time stuck, contacts) cover the run until then.
    """

    def __init__(
        self, scenario: Any, *, stuck_window_s: float = 20.0, stuck_radius_m: float = 0.25
    ) -> None:
        robot = scenario.navigated[0]
        self._id = robot.id
        self._goal = (float(robot.goal[0]), float(robot.goal[1]))
        self._tol = float(scenario.arrival_tolerance_m)
        self._limit_s = float(scenario.duration_s)
        self._vmax = m.max_speed_mps(scenario.robot)
        self._window = max(1, round(stuck_window_s / scenario.control_dt_s))
        self._radius = float(stuck_radius_m)
        self._xy = np.zeros((math.ceil(self._limit_s / scenario.control_dt_s) + 2, 2))
        self._n = 0
        self.reason = ""  # "out of time", "stuck", or "" (not ended early)

    def on_frame(self, frame: Frame) -> None:
        tr = frame.truth[self._id]
        x, y = tr.x_m, tr.y_m
        k = self._n
        if k < self._xy.shape[0]:
            self._xy[k] = (x, y)
            self._n = k + 1
        left = math.hypot(self._goal[0] - x, self._goal[1] - y) - self._tol
        if left > self._vmax * (self._limit_s - frame.time_s) + 1e-9:
            self.reason = "out of time"
        elif self._n > self._window:
            d = self._xy[self._n - self._window - 1 : self._n] - (x, y)
            if float(np.max(d[:, 0] ** 2 + d[:, 1] ** 2)) < self._radius**2:
                self.reason = "stuck"

    def should_stop(self) -> bool:
        return bool(self.reason)


@dataclass(frozen=True)
class GeneralizeTask:
    family: str
    index: int
    methods: tuple[str, ...]
    seed: int = 0
    noise: bool = False
    keep_paths: bool = False
    early_end: bool = True  # EarlyEnd: stop an episode that cannot succeed or is stuck


def episode_record(result: Any, task: GeneralizeTask, method: str) -> dict[str, Any]:
    """The metrics of one episode (``result``: a :class:`sim.recorder.RunResult`)."""
    r = result.navigated[0]
    clear = [c for c in (r.min_clearance_m, r.min_wall_clearance_m) if c is not None]
    traj = result.trajectory
    stuck = 0.0
    if traj is not None and traj.t_s.size:
        i = traj.robot_ids.index(r.id)
        end = traj.t_s.size if r.arrival_tick is None else int(r.arrival_tick) + 1
        stuck = m.stuck_time_s(traj.t_s[:end], traj.state[:end, i, 0:2])
    return {
        "family": task.family,
        "layout": task.index,
        "layout_seed": task.seed,
        "method": method,
        "noise": task.noise,
        "early_end": task.early_end,
        "seed": result.seed,
        "success": bool(r.reached),
        "time_s": r.time_s,
        "time_limit_s": result.duration_s,
        "t_over_tstar": r.t_over_tstar,
        "l_over_lstar": r.l_over_lstar,
        "l_star_m": r.l_star_m,
        "t_star_s": r.t_star_s,
        "contacts": r.collisions,
        "min_clearance_m": min(clear) if clear else None,
        "min_obstacle_clearance_m": r.min_clearance_m,
        "sharp_turns": r.sharp_turns,
        "stuck_s": stuck,
        "final_distance_m": r.final_distance_m,
    }


def run_generalize_task(task: GeneralizeTask) -> dict[str, Any]:
    """One layout, every method → {"records": [...], "paths": {method: (T, 2)}, "scenario"}."""
    from sim.runner import run_inproc

    t_layout = time.process_time()
    sc, graph = generate_layout_and_graph(task.family, task.index, seed=task.seed, noise=task.noise)
    layout_cpu_s = time.process_time() - t_layout
    records = []
    paths: dict[str, FloatArray] = {}
    for meth in task.methods:
        t0 = time.process_time()
        stop = EarlyEnd(sc) if task.early_end else None
        result = run_inproc(sc, seed=task.index, planner=meth, graph=graph, stop=stop)
        rec = episode_record(result, task, meth)
        rec["cpu_s"] = time.process_time() - t0
        # generating and checking the layout, counted once: on the layout's first episode
        rec["layout_cpu_s"] = layout_cpu_s if not records else 0.0
        rec["ended_early"] = "" if stop is None else stop.reason
        records.append(rec)
        if task.keep_paths and result.trajectory is not None:
            paths[meth] = result.trajectory.state[::_PATH_STRIDE, 0, 0:2].copy()
    return {"records": records, "paths": paths, "scenario": sc if task.keep_paths else None}


# ------------------------------------------------------------------------------ aggregate


def _pct(values: Sequence[Any], q: float) -> float | None:
    xs = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    return float(np.percentile(xs, q)) if xs else None


def _mean(values: Sequence[Any]) -> float | None:
    xs = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    return float(np.mean(xs)) if xs else None


def _row(family: str, method: str, recs: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    n = len(recs)
    ok = [r for r in recs if r["success"]]
    lo, hi = wilson_interval(len(ok), n)
    return {
        "family": family,
        "method": method,
        "label": METHOD_LABELS.get(method, method),
        "runs": n,
        "arrived": len(ok),
        "success": len(ok) / n if n else None,
        "success_ci95": [lo, hi],
        "contacts_per_run": _mean([r["contacts"] for r in recs]),
        "runs_with_contact": sum(1 for r in recs if r["contacts"]),
        "min_clearance_median_m": _pct([r["min_clearance_m"] for r in recs], 50),
        "min_clearance_p5_m": _pct([r["min_clearance_m"] for r in recs], 5),
        "t_over_tstar_median": _pct([r["t_over_tstar"] for r in ok], 50),
        "t_over_tstar_p90": _pct([r["t_over_tstar"] for r in ok], 90),
        "sharp_turns_per_run": _mean([r["sharp_turns"] for r in recs]),
        "stuck_s_per_run": _mean([r["stuck_s"] for r in recs]),
        "cpu_s_per_run": _mean([r.get("cpu_s") for r in recs]),
    }


def complete_layouts(records: Sequence[Mapping[str, Any]]) -> int:
    """The largest n such that every (family, method) seen has layouts 0..n−1 (a partial run
    is cut there, so every family and method is scored on the same layouts)."""
    fams = {str(r["family"]) for r in records}
    meths = {str(r["method"]) for r in records}
    have = {(str(r["family"]), str(r["method"]), int(r["layout"])) for r in records}
    n = 0
    while all((f, mt, n) in have for f in fams for mt in meths):
        n += 1
    return n


def generalize_rows(records: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per (family, method) in family order, then per method over all families ("all")."""
    methods: list[str] = []
    for r in records:
        if r["method"] not in methods:
            methods.append(str(r["method"]))
    fams = [f for f in FAMILIES if any(r["family"] == f for r in records)]
    rows = []
    for fam in [*fams, "all"]:
        for meth in methods:
            recs = [r for r in records if r["method"] == meth and fam in ("all", r["family"])]
            if recs:
                rows.append(_row(fam, meth, recs))
    return rows


def _f(v: float | None, digits: int = 2) -> str:
    return "—" if v is None else f"{v:.{digits}f}"


def write_generalize_table(
    out_dir: str | Path,
    records: Sequence[Mapping[str, Any]],
    *,
    meta: Mapping[str, Any] | None = None,
) -> tuple[Path, Path]:
    """``out_dir/table.md`` and ``out_dir/table.json`` (rows and every episode)."""
    rows = generalize_rows(records)
    meta = dict(meta or {})
    p = LayoutParams()
    doc = {
        "benchmark": "generalize",
        "meta": meta,
        "layout_params": {k: getattr(p, k) for k in p.__dataclass_fields__},
        "rows": rows,
        "episodes": [dict(r) for r in records],
    }
    lines = md_head("Generalization benchmark (generated layouts)", meta)
    lines.append(
        "success: arrived within the layout's time limit (Wilson 95 % interval); contacts per "
        "run (runs with any); min clearance: robot surface to the nearest obstacle or arena "
        "wall, median and 5th percentile over runs; T/T* median and 90th percentile over the "
        "runs that arrived; sharp turns and time stuck (< 0.10 m of progress in 2 s) per run."
    )
    lines.append("")
    header = [
        "family",
        "method",
        "success",
        "95 % CI",
        "contacts/run (runs)",
        "clear med m",
        "clear p5 m",
        "T/T* med",
        "T/T* p90",
        "sharp/run",
        "stuck s/run",
        "cpu s/run",
    ]
    body = []
    for r in rows:
        lo, hi = r["success_ci95"]
        body.append(
            [
                f"**{r['family']}**" if r["family"] == "all" else r["family"],
                r["label"],
                f"{r['arrived']}/{r['runs']} ({100 * r['success']:.0f} %)",
                f"{100 * lo:.0f}–{100 * hi:.0f} %",
                f"{_f(r['contacts_per_run'])} ({r['runs_with_contact']})",
                _f(r["min_clearance_median_m"], 3),
                _f(r["min_clearance_p5_m"], 3),
                _f(r["t_over_tstar_median"]),
                _f(r["t_over_tstar_p90"]),
                _f(r["sharp_turns_per_run"], 1),
                _f(r["stuck_s_per_run"], 1),
                _f(r["cpu_s_per_run"], 2),
            ]
        )
    lines += md_table(header, body)
    return write_table(out_dir, doc, lines)
