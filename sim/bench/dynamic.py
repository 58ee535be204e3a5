"""The dynamic bench: soccer-field scenes with K scripted movers, in-process.

:func:`dynamic_scenario` builds a soccer-field scene from (K, episode): a 12 × 9 m field,
:data:`DYN_NAVIGATED` navigated robots crossing to the far side, and K scripted movers
(waypoint loops, bouncers, random walkers) in the middle; the scene depends only on (K,
episode), so every method meets the same scenes.  Sensor noise and the Kalman pose are on.
One episode per (K, method, episode) (:class:`DynamicTask`, run by :func:`run_dynamic_task`,
world seed = episode); :func:`dynamic_record` is its :func:`sim.bench.episode.episode_metrics`
with the task's keys in front.  The aggregate (:func:`dynamic_rows`, one row per (method, K),
:func:`sim.bench.episode.summarize_episodes`) gives the success rate (fraction of
navigated-robot runs that arrive in time, with a Wilson 95 % interval), the all-arrived episode
rate, collisions, crash fouls and T/T*; :func:`write_dynamic_table` writes ``table.md`` and
``table.json``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sim.bench.episode import NOISY_SENSORS, episode_metrics, run_episode, summarize_episodes
from sim.bench.paper import PAPER_METHODS
from sim.bench.swap import fleet_factory, takes_peers
from sim.bench.tables import (
    METHOD_LABELS,
    Target,
    json_row,
    md_head,
    md_table,
    md_targets,
    write_table,
)
from sim.recorder import RunResult
from sim.scenario import FieldSpec, MoverSpec, RobotSpec, Scenario

__all__ = [
    "DYNAMIC_METHODS",
    "DYN_DURATION_S",
    "DYN_FIELD",
    "DYN_MOVERS",
    "DYN_NAVIGATED",
    "DynamicTask",
    "dynamic_record",
    "dynamic_rows",
    "dynamic_scenario",
    "dynamic_targets",
    "run_dynamic_task",
    "write_dynamic_table",
]

# the dynamic scenes have no static obstacles to know, so the two hybrid A*s differ little there
DYNAMIC_METHODS: tuple[str, ...] = ("pfoa", "pfoa-paper", "bug", "hybrid-astar", "apf")
DYN_MOVERS: tuple[int, ...] = (0, 2, 5, 10)
DYN_NAVIGATED = 4
DYN_FIELD = FieldSpec(x_min_m=-6.0, y_min_m=-4.5, x_max_m=6.0, y_max_m=4.5, walls=True)
DYN_DURATION_S = 45.0
_DYN_TAG = 0x5D1A  # separates the scene RNG from the world's noise streams
_MOVER_KINDS = ("waypoints", "bounce", "random_walk")
_MIN_SEP_M = 0.8  # centre-to-centre between any two robots at the start (and between goals)


def dynamic_scenario(
    k_movers: int,
    episode: int,
    *,
    method: str = "pfoa",
    n_navigated: int = DYN_NAVIGATED,
    duration_s: float = DYN_DURATION_S,
) -> Scenario:
    """A soccer-field scene with ``n_navigated`` robots and ``k_movers`` movers.

    The layout depends only on (``k_movers``, ``episode``) — not on the method — through its own
    seeded generator.  Navigated robots alternate blue (start x ∈ [−5.3, −4.3], goal x ∈ [4.3,
    5.3]) and yellow (mirrored), y ∈ [−3.8, 3.8]; movers start in the middle third
    (x ∈ [−3, 3]) and cycle through waypoint loops (2–4 random waypoints), bouncers and random
    walkers at 0.2–0.5 m/s.  Every start is ≥ 0.8 m (centres) from every other start, and every
    goal from every other goal.
    """
    if k_movers < 0 or n_navigated < 1:
        raise ValueError("need k_movers >= 0 and n_navigated >= 1")
    rng = np.random.default_rng(np.random.SeedSequence([_DYN_TAG, int(k_movers), int(episode)]))
    starts: list[tuple[float, float]] = []
    robots = _navigated_robots(rng, n_navigated, method, starts)
    robots += _movers(rng, k_movers, starts)
    return Scenario(
        name=f"dyn-k{k_movers}-e{episode}",
        description=f"dynamic benchmark: {n_navigated} navigated robots, {k_movers} movers, "
        f"episode {episode}",
        field=DYN_FIELD,
        robots=tuple(robots),
        sensors=NOISY_SENSORS,
        duration_s=duration_s,
        paper_mode=False,
    )


def _draw(
    rng: np.random.Generator, xlo: float, xhi: float, others: Sequence[tuple[float, float]]
) -> tuple[float, float]:
    """A point with x ∈ [xlo, xhi], y ∈ [−3.8, 3.8], ≥ 0.8 m from each of ``others``."""
    for _ in range(10_000):
        p = (float(rng.uniform(xlo, xhi)), float(rng.uniform(-3.8, 3.8)))
        if all(math.hypot(p[0] - q[0], p[1] - q[1]) >= _MIN_SEP_M for q in others):
            return p
    raise RuntimeError("dynamic_scenario: could not place a robot (too many robots?)")


def _navigated_robots(
    rng: np.random.Generator, n_navigated: int, method: str, starts: list[tuple[float, float]]
) -> list[RobotSpec]:
    """Blue and yellow in turn, each crossing to the far side; appends the starts."""
    goals: list[tuple[float, float]] = []
    robots: list[RobotSpec] = []
    for i in range(n_navigated):
        blue = i % 2 == 0
        home, away = ((-5.3, -4.3), (4.3, 5.3)) if blue else ((4.3, 5.3), (-5.3, -4.3))
        s = _draw(rng, *home, starts)
        g = _draw(rng, *away, goals)
        starts.append(s)
        goals.append(g)
        team = "blue" if blue else "yellow"
        num = i // 2 + 1
        yaw = math.atan2(g[1] - s[1], g[0] - s[0])
        robots.append(
            RobotSpec(
                id=f"{team[0]}{num}",
                start=(s[0], s[1], yaw),
                goal=g,
                planner=method,
                team=team,  # type: ignore[arg-type]
            )
        )
    return robots


def _movers(
    rng: np.random.Generator, k_movers: int, starts: list[tuple[float, float]]
) -> list[RobotSpec]:
    """Waypoint loops, bouncers and random walkers in turn, in the middle third."""
    robots: list[RobotSpec] = []
    for j in range(k_movers):
        p = _draw(rng, -3.0, 3.0, starts)
        starts.append(p)
        kind = _MOVER_KINDS[j % len(_MOVER_KINDS)]
        speed = float(rng.uniform(0.2, 0.5))
        heading = float(rng.uniform(-math.pi, math.pi))
        if kind == "waypoints":
            n_wp = int(rng.integers(2, 5))
            wps = tuple(
                (float(rng.uniform(-3.5, 3.5)), float(rng.uniform(-3.8, 3.8))) for _ in range(n_wp)
            )
            mover = MoverSpec(kind="waypoints", speed_mps=speed, waypoints=wps, loop=True)
            yaw = 0.0
        else:
            mover = MoverSpec(
                kind=kind,  # type: ignore[arg-type]
                speed_mps=speed,
                heading_rad=heading,
                turn_interval_s=float(rng.uniform(1.5, 3.0)),
            )
            yaw = heading
        robots.append(RobotSpec(id=f"m{j + 1}", start=(p[0], p[1], yaw), planner=None, mover=mover))
    return robots


@dataclass(frozen=True)
class DynamicTask:
    k_movers: int
    method: str
    episode: int
    n_navigated: int = DYN_NAVIGATED
    duration_s: float = DYN_DURATION_S
    fleet: str | None = None  # "on"/"off": fleet awareness of a planner that takes peers

    @property
    def key(self) -> tuple[int, str, int]:
        return (self.k_movers, self.method, self.episode)


def dynamic_record(result: RunResult, task: DynamicTask) -> dict[str, Any]:
    """One dynamic episode: the task's keys, then :func:`episode_metrics` (JSON-ready)."""
    return {
        "k_movers": task.k_movers,
        "method": task.method,
        "episode": task.episode,
        **episode_metrics(result),
    }


def run_dynamic_task(task: DynamicTask) -> dict[str, Any]:
    """One dynamic episode (world seed = episode) → its record, with the wall time."""
    sc = dynamic_scenario(
        task.k_movers,
        task.episode,
        method=task.method,
        n_navigated=task.n_navigated,
        duration_s=task.duration_s,
    )
    if task.fleet is None or not takes_peers(task.method):
        episode = run_episode(sc, None, task.episode)  # the scene names the method
        result, wall_s = episode.result, episode.wall_s
    else:
        from sim.runner import run_inproc

        t0 = time.perf_counter()
        result = run_inproc(sc, seed=task.episode, planner_factory=fleet_factory(task.fleet))
        wall_s = time.perf_counter() - t0
    rec = dynamic_record(result, task)
    if task.fleet is not None:
        rec["fleet"] = task.fleet if takes_peers(task.method) else "off"
    rec["wall_s"] = wall_s
    return rec


def dynamic_rows(records: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per (method, K), sorted: success rates, collisions, fouls, T/T*."""
    groups: dict[tuple[str, int], list[Mapping[str, Any]]] = {}
    for r in records:
        groups.setdefault((str(r["method"]), int(r["k_movers"])), []).append(r)
    order = {mth: i for i, mth in enumerate(PAPER_METHODS)}
    rows = []
    for (meth, k), recs in sorted(groups.items(), key=lambda kv: (order.get(kv[0][0], 99), kv[0])):
        rows.append(
            {
                "method": meth,
                "label": METHOD_LABELS.get(meth, meth),
                "k_movers": k,
                **summarize_episodes(recs),
            }
        )
    return rows


def dynamic_targets(rows: Sequence[Mapping[str, Any]]) -> list[Target]:
    """The dynamic target: PFOA with 5 movers, success ≥ 95 % and no crash foul by a PFOA robot."""
    out = []
    for r in rows:
        if r["method"] != "pfoa" or r["k_movers"] != 5:
            continue
        out.append(
            Target(
                "dynamic, K = 5: PFOA success ≥ 95 %",
                r["success"] >= 0.95,
                f"{100 * r['success']:.1f} % ({r['arrived']}/{r['robot_runs']} robot runs, "
                f"{r['episodes']} episodes; 95 % CI {100 * r['success_ci95'][0]:.1f}–"
                f"{100 * r['success_ci95'][1]:.1f} %)",
            )
        )
        out.append(
            Target(
                "dynamic, K = 5: no crash foul by a PFOA robot",
                r["fouls_by_navigated"] == 0,
                f"{r['fouls_by_navigated']} fouls by PFOA robots "
                f"({r['fouls_by_movers']} by movers)",
            )
        )
    return out


def write_dynamic_table(
    out_dir: str | Path,
    records: Sequence[Mapping[str, Any]],
    *,
    meta: Mapping[str, Any] | None = None,
) -> tuple[Path, Path]:
    """``out_dir/table.md`` and ``out_dir/table.json`` of the dynamic benchmark."""
    rows = dynamic_rows(records)
    targets = dynamic_targets(rows)
    meta = dict(meta or {})
    doc = {
        "benchmark": "dynamic",
        "meta": meta,
        "rows": [json_row(r) for r in rows],
        "targets": [t.to_dict() for t in targets],
    }
    lines = md_head("Dynamic benchmark (soccer field, K scripted movers)", meta)
    lines.append(
        "success: navigated-robot runs that arrive within the time limit (Wilson 95 % interval); "
        "all arrived: episodes in which every navigated robot arrives; clean: arrived with no "
        "contact at all. Collisions and contacts per robot run (mean ± sd); crash fouls summed "
        "over all episodes (RoboCup SSL crashing rule). T/T* over arrived runs."
    )
    lines.append("")
    lines += _md_dynamic_rows(rows)
    if targets:
        lines += md_targets(targets)
    return write_table(out_dir, doc, lines)


def _md_dynamic_rows(rows: Sequence[Mapping[str, Any]]) -> list[str]:
    header = [
        "method",
        "K",
        "episodes",
        "success",
        "95 % CI",
        "all arrived",
        "clean",
        "collisions/run",
        "static/run",
        "robot contacts/run",
        "fouls (nav)",
        "fouls (movers)",
        "T/T*",
        "wall s/ep",
    ]
    body = []
    for r in rows:
        lo, hi = r["success_ci95"]
        body.append(
            [
                r["label"],
                str(r["k_movers"]),
                str(r["episodes"]),
                f"{100 * r['success']:.1f} %",
                f"{100 * lo:.1f}–{100 * hi:.1f} %",
                f"{100 * r['episode_success']:.1f} %",
                f"{100 * r['clean_success']:.1f} %",
                r["collisions_per_run"].fmt(2),
                r["static_collisions_per_run"].fmt(2),
                r["robot_contacts_per_run"].fmt(2),
                str(r["fouls_by_navigated"]),
                str(r["fouls_by_movers"]),
                r["t_over_tstar"].fmt(2),
                r["wall_s_per_episode"].fmt(1),
            ]
        )
    return md_table(header, body)
