"""One bench episode: a scenario, a method and a seed in, the run and its metrics out.

- ``run_episode(scenario, method, seed) -> Episode``: one lockstep in-process run
  (:func:`sim.runner.run_inproc`); ``method`` is the planner every navigated robot uses (None:
  each robot's own, as the scenario says). ``Episode.result`` is the
  :class:`~sim.recorder.RunResult`, ``Episode.wall_s`` the wall seconds it took,
  ``Episode.metrics()`` its :func:`episode_metrics`.
- ``episode_metrics(result) -> dict``: JSON-ready metrics of one episode: per navigated robot
  (arrival, time, T/T*, collisions, contacts, crash fouls, clearance to other robots, final
  distance) and episode totals (all arrived, end time, crash fouls by navigated robots and by
  movers, contact begins).
- ``summarize_episodes(records) -> dict``: the aggregate of a group of such records (success
  rate over robot runs with its Wilson 95 % interval, the all-arrived episode rate, clean
  success, collisions and contacts per robot run, crash fouls, T/T* over arrived runs, wall time
  per episode) — a bench groups its records (by method and whatever it varies) and makes each
  group a table row.
- ``with_noise(scenario)``: sensor noise (IR, GPS, IMU) and the Kalman pose on.

Crash fouls (the RoboCup SSL crashing rule, docs/referee.md) come from the recorded contact
``begin`` events through :func:`sim.metrics.crash_fouls`: the recorder's per-robot count over
the robot's active window, and the episode totals over all events attributed to navigated robots
and to movers. It is the same rule as ``services.referee.rules.classify_contact`` (a test checks
that the two agree on recorded contacts); ``sim`` does not import ``services``.
"""

from __future__ import annotations

import dataclasses as dc
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from sim import metrics as m
from sim.bench.stats import stat, wilson_interval
from sim.recorder import RunResult
from sim.scenario import GpsNoise, ImuNoise, IrNoise, Scenario, SensorSpec

__all__ = [
    "NOISY_SENSORS",
    "Episode",
    "episode_metrics",
    "run_episode",
    "summarize_episodes",
    "with_noise",
]

NOISY_SENSORS = SensorSpec(
    ir=IrNoise(enabled=True),
    gps=GpsNoise(enabled=True),
    imu=ImuNoise(enabled=True),
    use_kalman_pose=True,
)


def with_noise(scenario: Scenario) -> Scenario:
    """``scenario`` with sensor noise and the Kalman pose on (and paper mode off)."""
    return dc.replace(scenario, paper_mode=False, sensors=NOISY_SENSORS)


@dataclass(frozen=True, eq=False)
class Episode:
    result: RunResult
    wall_s: float

    def metrics(self) -> dict[str, Any]:
        return episode_metrics(self.result)


def run_episode(scenario: Scenario, method: str | None, seed: int) -> Episode:
    """Run ``scenario`` (world seed ``seed``) with ``method`` for every navigated robot."""
    from sim.runner import run_inproc

    t0 = time.perf_counter()
    result = run_inproc(scenario, seed=seed, planner=method)
    return Episode(result, time.perf_counter() - t0)


def episode_metrics(result: RunResult) -> dict[str, Any]:
    """Per navigated robot and episode totals (JSON-ready)."""
    ids = {r.id for r in result.robots}
    nav_ids = {r.id for r in result.navigated}
    begins = [e for e in result.events if e.get("type") == "contact" and e.get("kind") == "begin"]
    fouls = m.crash_fouls(begins, ids)
    robots = [
        {
            "id": r.id,
            "reached": bool(r.reached),
            "time_s": r.time_s,
            "t_over_tstar": r.t_over_tstar,
            "collisions": r.collisions,
            "static_collisions": r.static_collisions,
            "robot_contacts": r.robot_contacts,
            "crash_fouls": r.crash_fouls,
            "min_robot_clearance_m": r.min_robot_clearance_m,
            "final_distance_m": r.final_distance_m,
        }
        for r in result.navigated
    ]
    return {
        "seed": result.seed,
        "n_navigated": len(nav_ids),
        "time_limit_s": result.duration_s,
        "all_arrived": result.all_arrived,
        "end_time_s": result.end_time_s,
        "robots": robots,
        "fouls_by_navigated": sum(v for k, v in fouls.items() if k in nav_ids),
        "fouls_by_movers": sum(v for k, v in fouls.items() if k not in nav_ids),
        "contact_begins": len(begins),
    }


def summarize_episodes(records: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The aggregate of records in the :func:`episode_metrics` form (``wall_s`` when present)."""
    bots = [b for r in records for b in r["robots"]]
    n = len(bots)
    ok = sum(1 for b in bots if b["reached"])
    clean = sum(1 for b in bots if b["reached"] and b["collisions"] == 0)
    lo, hi = wilson_interval(ok, n)
    return {
        "episodes": len(records),
        "robot_runs": n,
        "arrived": ok,
        "success": ok / n if n else math.nan,
        "success_ci95": [lo, hi],
        "episode_success": sum(1 for r in records if r["all_arrived"]) / len(records),
        "clean_success": clean / n if n else math.nan,
        "collisions_per_run": stat(b["collisions"] for b in bots),
        "static_collisions_per_run": stat(b["static_collisions"] for b in bots),
        "robot_contacts_per_run": stat(b["robot_contacts"] for b in bots),
        "fouls_by_navigated": sum(int(r["fouls_by_navigated"]) for r in records),
        "fouls_by_movers": sum(int(r["fouls_by_movers"]) for r in records),
        "t_over_tstar": stat(b["t_over_tstar"] for b in bots if b["reached"]),
        "wall_s_per_episode": stat(r.get("wall_s") for r in records),
    }
