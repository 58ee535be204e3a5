"""The swap benchmark: robots exchanging places, the encounters a fleet must resolve.

Two layouts, both on the 12 × 9 m soccer field with sensor noise and the Kalman pose on (as in
the dynamic benchmark), run in-process and lockstep; the world seed is the episode, so episodes
differ by their noise only:

- **circle** — :func:`circle_scenario`: N robots evenly spaced on a circle of radius
  :data:`CIRCLE_RADIUS_M` around the centre spot, each driving to the diametrically opposite
  point.  All N meet in the middle at once: the symmetric encounter that a potential field
  resolves worst.  ``soccer-swap-8`` is the N = 8 case as a scenario file.
- **corridor** — :func:`corridor_scenario`: two robots head-on in a straight corridor
  :data:`CORRIDOR_WIDTH_M` wide (walls as segments), room for both to pass but not much more.

Per episode (:func:`swap_record`): whether all arrived in time, robot–robot contacts and all
contacts, each robot's T/T_line (arrival time over the straight-line time |goal − start| /
v_max, v_max from :func:`sim.metrics.max_speed_mps`) and the smallest robot–robot clearance
(surface to surface) of the episode.  :func:`swap_rows` aggregates per (layout, N, method,
fleet), :func:`write_swap_table` writes ``table.md`` and ``table.json``.

``fleet``: whether the planners get their peers (the other robots' published poses, see
:mod:`pfoa.peers`) — ``on`` asks the planner for fleet awareness through its
``peers.enabled`` parameter, ``off`` builds it without; a planner without that parameter can
only run ``off``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pfoa.geometry import StaticMap
from pfoa.interface import PlannerProtocol
from pfoa.registry import make_planner
from sim import metrics as m
from sim.bench.episode import NOISY_SENSORS
from sim.bench.stats import stat
from sim.bench.tables import METHOD_LABELS, json_row, md_head, md_table, write_table
from sim.recorder import RunResult
from sim.scenario import FieldSpec, ObstacleSpec, RobotSpec, Scenario

__all__ = [
    "CIRCLE_RADIUS_M",
    "CORRIDOR_WIDTH_M",
    "SWAP_DURATION_S",
    "SWAP_FLEET",
    "SWAP_METHODS",
    "SWAP_SIZES",
    "SwapTask",
    "circle_scenario",
    "corridor_scenario",
    "run_swap_task",
    "swap_record",
    "swap_rows",
    "takes_peers",
    "write_swap_table",
]

CIRCLE_RADIUS_M = 1.5
CORRIDOR_WIDTH_M = 1.4
CORRIDOR_LENGTH_M = 8.0
SWAP_SIZES: tuple[int, ...] = (4, 8, 12)
SWAP_METHODS: tuple[str, ...] = ("pfoa", "pfoa-paper", "apf")
SWAP_FLEET: tuple[str, ...] = ("off", "on")
SWAP_DURATION_S = 60.0
SWAP_FIELD = FieldSpec(x_min_m=-6.0, y_min_m=-4.5, x_max_m=6.0, y_max_m=4.5, walls=True)


def circle_scenario(
    n: int, *, method: str = "pfoa", duration_s: float = SWAP_DURATION_S
) -> Scenario:
    """N robots on a circle of radius 1.5 m, robot k at angle 2πk/N facing the centre, goal at
    the opposite point; ids b1, y1, b2, y2, … (teams alternate around the circle)."""
    if n < 2:
        raise ValueError("a swap needs at least 2 robots")
    robots = []
    for k in range(n):
        a = 2.0 * math.pi * k / n
        x, y = _r(CIRCLE_RADIUS_M * math.cos(a)), _r(CIRCLE_RADIUS_M * math.sin(a))
        team = "blue" if k % 2 == 0 else "yellow"
        rid = f"{team[0]}{k // 2 + 1}"
        yaw = math.atan2(-y - y, -x - x)  # facing the goal, as a scenario file's default
        robots.append(
            RobotSpec(
                id=rid,
                start=(x, y, yaw),
                goal=(-x, -y),
                planner=method,
                team=team,  # type: ignore[arg-type]
            )
        )
    return Scenario(
        name=f"swap-circle-{n}",
        description=f"swap benchmark: {n} robots exchanging places across a "
        f"{2 * CIRCLE_RADIUS_M:g} m circle",
        field=SWAP_FIELD,
        robots=tuple(robots),
        sensors=NOISY_SENSORS,
        duration_s=duration_s,
        paper_mode=False,
    )


def corridor_scenario(*, method: str = "pfoa", duration_s: float = SWAP_DURATION_S) -> Scenario:
    """Two robots head-on in a corridor 1.4 m wide and 8 m long along the x axis: b1 from
    (−3, 0) to (3, 0), y1 the other way."""
    h = CORRIDOR_WIDTH_M / 2.0
    x0 = CORRIDOR_LENGTH_M / 2.0
    walls = ((-x0, -h, x0, -h), (-x0, h, x0, h))
    robots = (
        RobotSpec(id="b1", start=(-3.0, 0.0, 0.0), goal=(3.0, 0.0), planner=method, team="blue"),
        RobotSpec(
            id="y1", start=(3.0, 0.0, math.pi), goal=(-3.0, 0.0), planner=method, team="yellow"
        ),
    )
    return Scenario(
        name="swap-corridor-2",
        description="swap benchmark: two robots head-on in a 1.4 m corridor",
        field=SWAP_FIELD,
        obstacles=ObstacleSpec(segments=walls),
        robots=robots,
        sensors=NOISY_SENSORS,
        duration_s=duration_s,
        paper_mode=False,
    )


def _r(v: float) -> float:
    """Scenario coordinates to 1 µm (so a scenario file can state them exactly)."""
    return round(v, 6)


# ------------------------------------------------------------------------------ episodes


@dataclass(frozen=True)
class SwapTask:
    layout: str  # "circle" or "corridor"
    n: int  # robots (2 for the corridor)
    method: str
    fleet: str  # "on" or "off"
    episode: int
    duration_s: float = SWAP_DURATION_S

    @property
    def key(self) -> tuple[str, int, str, str, int]:
        return (self.layout, self.n, self.method, self.fleet, self.episode)

    def scenario(self) -> Scenario:
        if self.layout == "circle":
            return circle_scenario(self.n, method=self.method, duration_s=self.duration_s)
        if self.layout == "corridor":
            return corridor_scenario(method=self.method, duration_s=self.duration_s)
        raise ValueError(f"unknown swap layout {self.layout!r}")


def fleet_factory(fleet: str) -> Any:
    """A planner factory for :func:`sim.runner.run_inproc`: ``on`` builds every planner with
    fleet awareness (``peers.enabled``), ``off`` without it (a planner that has no ``peers``
    parameters is IR-only anyway: ``off`` builds it as the registry does, ``on`` is an error)."""
    if fleet not in ("on", "off"):
        raise ValueError(f"fleet must be 'on' or 'off', not {fleet!r}")

    def factory(
        name: str, spec: RobotSpec, scenario: Scenario, world_map: StaticMap
    ) -> PlannerProtocol:
        kw: dict[str, Any] = {"robot": scenario.robot, "world_map": world_map}
        kw["paper_mode"] = scenario.paper_mode
        try:
            return make_planner(name, **kw, **{"peers.enabled": fleet == "on"})
        except ValueError:
            if fleet == "on":
                raise
            return make_planner(name, **kw)

    return factory


def swap_record(result: RunResult, task: SwapTask, scenario: Scenario) -> dict[str, Any]:
    """One swap episode (JSON-ready): arrivals, contacts, T/T_line, robot–robot clearance."""
    v_max = m.max_speed_mps(scenario.robot)
    specs = {r.id: r for r in scenario.navigated}
    begins = [e for e in result.events if e.get("type") == "contact" and e.get("kind") == "begin"]
    robots = []
    for r in result.navigated:
        spec = specs[r.id]
        assert spec.goal is not None
        t_line = math.hypot(spec.goal[0] - spec.start[0], spec.goal[1] - spec.start[1]) / v_max
        robots.append(
            {
                "id": r.id,
                "reached": bool(r.reached),
                "time_s": r.time_s,
                "t_over_tline": (r.time_s / t_line) if r.reached and r.time_s else None,
                "robot_contacts": r.robot_contacts,
                "collisions": r.collisions,
                "min_robot_clearance_m": r.min_robot_clearance_m,
            }
        )
    clearances = [
        float(r.min_robot_clearance_m)
        for r in result.navigated
        if r.min_robot_clearance_m is not None
    ]
    return {
        "layout": task.layout,
        "n": task.n,
        "method": task.method,
        "fleet": task.fleet,
        "episode": task.episode,
        "seed": result.seed,
        "time_limit_s": task.duration_s,
        "all_arrived": result.all_arrived,
        "end_time_s": result.end_time_s,
        "contact_begins": len(begins),
        "robot_contacts": sum(1 for e in begins if _robot_pair(e, specs)),
        "min_robot_clearance_m": min(clearances) if clearances else None,
        "robots": robots,
    }


def _robot_pair(event: Mapping[str, Any], robots: Mapping[str, Any]) -> bool:
    a, b = event.get("a"), event.get("b")
    return a in robots and b in robots


def run_swap_task(task: SwapTask) -> dict[str, Any]:
    """One swap episode (world seed = episode) → its record, with the wall time."""
    from sim.runner import run_inproc

    t0 = time.perf_counter()
    sc = task.scenario()
    result = run_inproc(sc, seed=task.episode, planner_factory=fleet_factory(task.fleet))
    rec = swap_record(result, task, sc)
    rec["wall_s"] = time.perf_counter() - t0
    return rec


# ------------------------------------------------------------------------------ tables


def swap_rows(records: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per (layout, N, method, fleet), sorted: arrivals, contacts, T/T_line, clearance."""
    groups: dict[tuple[str, int, str, str], list[Mapping[str, Any]]] = {}
    for r in records:
        key = (str(r["layout"]), int(r["n"]), str(r["method"]), str(r["fleet"]))
        groups.setdefault(key, []).append(r)
    rows = []
    for (layout, n, meth, fleet), recs in sorted(groups.items()):
        bots = [b for r in recs for b in r["robots"]]
        clear = [r["min_robot_clearance_m"] for r in recs if r["min_robot_clearance_m"] is not None]
        rows.append(
            {
                "layout": layout,
                "n": n,
                "method": meth,
                "label": METHOD_LABELS.get(meth, meth),
                "fleet": fleet,
                "episodes": len(recs),
                "all_arrived": sum(1 for r in recs if r["all_arrived"]),
                "arrived": sum(1 for b in bots if b["reached"]),
                "robot_runs": len(bots),
                "robot_contacts": sum(int(r["robot_contacts"]) for r in recs),
                "contacts": sum(int(r["contact_begins"]) for r in recs),
                "t_over_tline": stat(b["t_over_tline"] for b in bots if b["reached"]),
                "t_over_tline_max": max(
                    (b["t_over_tline"] for b in bots if b["t_over_tline"] is not None),
                    default=None,
                ),
                "min_robot_clearance_m": min(clear) if clear else None,
                "wall_s_per_episode": stat(r.get("wall_s") for r in recs),
            }
        )
    return rows


def write_swap_table(
    out_dir: str | Path,
    records: Sequence[Mapping[str, Any]],
    *,
    meta: Mapping[str, Any] | None = None,
) -> tuple[Path, Path]:
    """``out_dir/table.md`` and ``out_dir/table.json`` of the swap benchmark."""
    rows = swap_rows(records)
    doc = {"benchmark": "swap", "meta": dict(meta or {}), "rows": [json_row(r) for r in rows]}
    lines = md_head("Swap benchmark (robots exchanging places)", dict(meta or {}))
    lines.append(
        "all arrived: episodes in which every robot arrives within the time limit; robot "
        "contacts: robot–robot contact begins summed over episodes (contacts: of any kind); "
        "T/T_line: arrival time over |goal − start| / v_max, mean ± sd over arrived runs, and "
        "the worst; clearance: the smallest robot–robot surface distance over all episodes."
    )
    lines.append("")
    header = [
        "layout",
        "N",
        "method",
        "fleet",
        "episodes",
        "all arrived",
        "arrived",
        "robot contacts",
        "contacts",
        "T/T_line",
        "worst T/T_line",
        "min clearance m",
        "wall s/ep",
    ]
    body = [
        [
            r["layout"],
            str(r["n"]),
            r["label"],
            r["fleet"],
            str(r["episodes"]),
            f"{r['all_arrived']}/{r['episodes']}",
            f"{r['arrived']}/{r['robot_runs']}",
            str(r["robot_contacts"]),
            str(r["contacts"]),
            r["t_over_tline"].fmt(2),
            "-" if r["t_over_tline_max"] is None else f"{r['t_over_tline_max']:.2f}",
            "-" if r["min_robot_clearance_m"] is None else f"{r['min_robot_clearance_m']:.3f}",
            r["wall_s_per_episode"].fmt(1),
        ]
        for r in rows
    ]
    lines += md_table(header, body)
    return write_table(out_dir, doc, lines)


def tasks(
    sizes: Sequence[int],
    methods: Sequence[str],
    fleet: Sequence[str],
    episodes: int,
    *,
    corridor: bool = True,
    duration_s: float = SWAP_DURATION_S,
) -> list[SwapTask]:
    """Episode-major: every layout, method and fleet setting of episode e before e + 1; an
    IR-only method (no peers) runs ``off`` only."""
    layouts = [("circle", n) for n in sizes] + ([("corridor", 2)] if corridor else [])
    return [
        SwapTask(layout, n, meth, fl, e, duration_s)
        for e in range(episodes)
        for layout, n in layouts
        for meth in methods
        for fl in _fleet_settings(meth, fleet)
    ]


def takes_peers(method: str) -> bool:
    """Whether planner ``method`` has fleet-awareness parameters (``peers.enabled``)."""
    try:
        make_planner(method, **{"peers.enabled": True})
    except ValueError:
        return False
    return True


def _fleet_settings(method: str, fleet: Sequence[str]) -> list[str]:
    """The fleet settings a method runs: all for one that takes peers; for one that does not
    (IR-only), ``off`` alone when asked for, else as asked (``on`` then fails, as it should)."""
    if not takes_peers(method):
        return ["off"] if "off" in fleet else list(fleet)
    return list(fleet)
