"""The paper's evaluation (Table 2) and a dynamic-obstacle benchmark, run in-process.

Two benchmarks, both lockstep and seeded (the same arguments give the same numbers):

**paper** — every method in :data:`PAPER_METHODS` on :data:`PAPER_SCENARIOS` (the three paper
arenas and the Koren–Borenstein layouts), one episode per (scenario, method, seed), each a
:func:`sim.runner.run_inproc` call.  The paper arenas run in paper mode (no noise, true pose), so
every seed gives the same run and sd = 0; ``noise=True`` switches sensor noise and the Kalman pose
on, so that seeds differ.  :func:`paper_rows` aggregates mean ± sd over seeds and puts the
paper's Table 2 (:data:`PAPER_TABLE2`) beside ours; :func:`write_paper_table` writes
``table.md`` and ``table.json``.

**dynamic** — :func:`dynamic_scenario` builds a soccer-field scene from (K, episode): a 12 × 9 m
field, :data:`DYN_NAVIGATED` navigated robots crossing to the far side, and K scripted movers
(waypoint loops, bouncers, random walkers) in the middle; the scene depends only on (K, episode),
so every method meets the same scenes.  Sensor noise and the Kalman pose are on.  Per episode
:func:`dynamic_record` keeps each navigated robot's arrival, contacts and crash fouls; the
aggregate (:func:`dynamic_rows`) gives the success rate (fraction of navigated-robot runs that
arrive in time, with a Wilson 95 % interval), the all-arrived episode rate, collisions, crash
fouls and T/T*.

Crash fouls (the RoboCup SSL crashing rule, docs/referee.md) come from the recorded contact
``begin`` events through :func:`sim.metrics.crash_fouls` (the recorder's per-robot count over the
robot's active window, and an episode total over all events attributed to navigated robots and
to movers).  It is the same rule as ``services.referee.rules.classify_contact`` (a test checks
that the two agree on recorded contacts); ``sim`` does not import ``services``.

Averages: time, speed, T/T* and L/L* are over the runs that arrived (they are undefined
otherwise); every other metric is over all runs.  sd is the sample standard deviation (0 for one
value).

:func:`trace_run` is a lockstep loop of its own over :class:`sim.world.World` and the planners
that keeps every command's :class:`pfoa.command.Diagnostics` (heading error, forces, CV,
histogram) for the figures (``sim.plots``); it steps the world exactly as the runner does.
"""

from __future__ import annotations

import dataclasses as dc
import json
import math
import multiprocessing as mp
import subprocess
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt

from sim import metrics as m
from sim.recorder import RobotResult, RunResult, has_arrived
from sim.scenario import (
    FieldSpec,
    GpsNoise,
    ImuNoise,
    IrNoise,
    MoverSpec,
    RobotSpec,
    Scenario,
    SensorSpec,
)

__all__ = [
    "DYNAMIC_METHODS",
    "DYN_MOVERS",
    "DYN_NAVIGATED",
    "METHOD_LABELS",
    "PAPER_METHODS",
    "PAPER_SCENARIOS",
    "PAPER_TABLE2",
    "DynamicTask",
    "PaperRow",
    "PaperTask",
    "Stat",
    "Trace",
    "dynamic_record",
    "dynamic_rows",
    "dynamic_scenario",
    "dynamic_targets",
    "git_commit",
    "paper_record",
    "paper_rows",
    "paper_scenario",
    "paper_targets",
    "run_dynamic_task",
    "run_paper_task",
    "run_tasks",
    "stat",
    "trace_run",
    "wilson_interval",
    "write_dynamic_table",
    "write_paper_table",
]

FloatArray = npt.NDArray[np.float64]
T = TypeVar("T")
R = TypeVar("R")

PAPER_METHODS: tuple[str, ...] = (
    "pfoa",
    "pfoa-paper",
    "bug",
    "hybrid-astar",
    "hybrid-astar-sensed",
    "apf",
)
# the dynamic scenes have no static obstacles to know, so the two hybrid A*s differ little there
DYNAMIC_METHODS: tuple[str, ...] = ("pfoa", "pfoa-paper", "bug", "hybrid-astar", "apf")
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
METHOD_LABELS: dict[str, str] = {
    "pfoa": "PFOA navigator",
    "pfoa-paper": "PFOA (paper)",
    "bug": "Bug",
    "hybrid-astar": "Hybrid A*",
    "hybrid-astar-sensed": "Hybrid A* (sensed)",
    "apf": "Potential field",
}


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


# ----------------------------------------------------------------------------------- stats


@dataclass(frozen=True)
class Stat:
    """Mean ± sample sd over ``n`` values (``n`` = 0: no value; mean and sd are nan)."""

    mean: float
    sd: float
    n: int

    def to_dict(self) -> dict[str, Any]:
        return {
            "mean": self.mean if math.isfinite(self.mean) else None,
            "sd": self.sd if math.isfinite(self.sd) else None,
            "n": self.n,
        }

    def fmt(self, digits: int = 2) -> str:
        if self.n == 0:
            return "—"
        if self.n == 1 or self.sd == 0.0:
            return f"{self.mean:.{digits}f}"
        return f"{self.mean:.{digits}f} ± {self.sd:.{digits}f}"


def stat(values: Iterable[float | int | bool | None]) -> Stat:
    """Mean and sample sd of the finite values (``None`` and nan are left out)."""
    xs = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    if not xs:
        return Stat(math.nan, math.nan, 0)
    a = np.asarray(xs)
    sd = float(np.std(a, ddof=1)) if a.size > 1 else 0.0
    return Stat(float(np.mean(a)), sd, int(a.size))


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95 % by default); (nan, nan) for n = 0."""
    if n <= 0:
        return math.nan, math.nan
    p = successes / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, centre - half), min(1.0, centre + half)


# ------------------------------------------------------------------------------ processes


def run_tasks(
    fn: Callable[[T], R],
    tasks: Sequence[T],
    *,
    jobs: int = 1,
    progress: bool = False,
    desc: str = "",
    on_result: Callable[[R], None] | None = None,
) -> list[R]:
    """``fn`` over ``tasks`` (in order of completion), in ``jobs`` ≤ 2 worker processes.

    ``fn`` must be a module-level function (pickled to the workers); ``on_result`` is called in
    this process as each result arrives (e.g. to append it to a file).
    """
    jobs = max(1, min(int(jobs), 2, len(tasks) or 1))
    bar = None
    if progress:
        from tqdm import tqdm  # type: ignore[import-untyped]

        bar = tqdm(total=len(tasks), desc=desc, unit="ep", file=sys.stderr, dynamic_ncols=True)
    out: list[R] = []
    try:
        if jobs == 1:
            results: Iterator[R] = map(fn, tasks)
            for r in results:
                out.append(r)
                if on_result is not None:
                    on_result(r)
                if bar is not None:
                    bar.update(1)
        else:
            ctx = mp.get_context("fork" if sys.platform.startswith("linux") else "spawn")
            with ctx.Pool(jobs) as pool:
                for r in pool.imap_unordered(fn, tasks, chunksize=1):
                    out.append(r)
                    if on_result is not None:
                        on_result(r)
                    if bar is not None:
                        bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return out


def git_commit(repo: str | Path | None = None) -> str:
    """The checkout's HEAD commit; ``$PFOA_SOCCER_COMMIT`` when set (a run from an exported
    snapshot of a commit), "unknown" outside git."""
    import os

    env = os.environ.get("PFOA_SOCCER_COMMIT")
    if env:
        return env
    root = Path(repo) if repo is not None else Path(__file__).resolve().parent.parent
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


# --------------------------------------------------------------------------- paper bench


NOISY_SENSORS = SensorSpec(
    ir=IrNoise(enabled=True),
    gps=GpsNoise(enabled=True),
    imu=ImuNoise(enabled=True),
    use_kalman_pose=True,
)


def paper_scenario(name: str, *, noise: bool = False) -> Scenario:
    """A built-in (or a TOML path); ``noise``: sensor noise and the Kalman pose on."""
    from sim.scenarios import load_scenario

    sc = load_scenario(name)
    if noise:
        sc = dc.replace(sc, paper_mode=False, sensors=NOISY_SENSORS)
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
    from sim.runner import run_inproc

    t0 = time.perf_counter()
    sc = paper_scenario(task.scenario, noise=task.noise)
    result = run_inproc(sc, seed=task.seed, planner=task.method)
    rec = paper_record(result)
    rec["scenario"] = task.scenario
    rec["method"] = task.method
    rec["noise"] = task.noise
    xy = None
    if task.keep_trajectory and result.trajectory is not None:
        i = result.trajectory.robot_ids.index(rec["robot"])
        xy = result.trajectory.state[:, i, 0:2].copy()
    wall = time.perf_counter() - t0
    rec["wall_s"] = wall
    return task, rec, xy, wall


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


@dataclass(frozen=True)
class Target:
    name: str
    met: bool
    detail: str

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "met": self.met, "detail": self.detail}


def paper_targets(rows: Sequence[Mapping[str, Any]]) -> list[Target]:
    """Targets for PFOA on each scenario: reached with 0 collisions, min clearance ≥
    0.30 m, T/T* ≤ 1.5, and (paper arenas) fewer sharp turns than Bug and hybrid A*."""
    by = {(r["scenario"], r["method"]): r for r in rows}
    out: list[Target] = []
    for (scen, meth), r in by.items():
        if meth != "pfoa":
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


def _md_table(header: Sequence[str], body: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |"]
    lines.append("|" + "|".join("---" for _ in header) + "|")
    lines += ["| " + " | ".join(row) + " |" for row in body]
    return lines


def _write_json(out: Path, doc: Mapping[str, Any]) -> Path:
    """``out/table.json`` (strict JSON: NaN/inf as null, numpy scalars as numbers)."""
    path = out / "table.json"
    path.write_text(json.dumps(doc, indent=2, allow_nan=False, default=_json_default) + "\n")
    return path


def _md_head(title: str, meta: Mapping[str, Any]) -> list[str]:
    """A table.md's title and its run's meta as a bullet list."""
    lines = [f"# {title}", ""]
    if meta:
        lines += [f"- {k}: `{v}`" for k, v in meta.items()]
        lines.append("")
    return lines


def _md_targets(targets: Sequence[Target]) -> list[str]:
    rows = [[t.name, "yes" if t.met else "**no**", t.detail] for t in targets]
    return ["", "## Targets", "", *_md_table(["target", "met", "measured"], rows)]


def write_paper_table(
    out_dir: str | Path,
    records: Sequence[Mapping[str, Any]],
    *,
    meta: Mapping[str, Any] | None = None,
) -> tuple[Path, Path]:
    """``out_dir/table.md`` and ``out_dir/table.json`` from the episode records."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = _attach_records(paper_rows(records), records)
    targets = paper_targets(rows)
    meta = dict(meta or {})
    # ---- json
    jrows = []
    for r in rows:
        jrows.append(
            {
                "scenario": r["scenario"],
                "method": r["method"],
                "label": r["label"],
                "runs": r["runs"],
                "arrived": r["arrived"],
                "seeds": r["seeds"],
                "ours": {k: s.to_dict() for k, s in r["ours"].items()},
                "paper": dc.asdict(r["paper"]) if r["paper"] is not None else None,
            }
        )
    doc = {
        "benchmark": "paper",
        "meta": meta,
        "metrics": [k for k, _, _, _ in PAPER_METRICS],
        "rows": jrows,
        "targets": [t.to_dict() for t in targets],
        "episodes": [dict(r) for r in records],
    }
    jpath = _write_json(out, doc)
    # ---- markdown
    lines = _md_head("Paper benchmark (Table 2 and the Koren–Borenstein layouts)", meta)
    lines.append(
        "Mean ± sd over seeds; time, speed, T/T* and L/L* over the runs that arrived. "
        "`paper …` columns: the paper's Table 2."
    )
    lines.append("")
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
    lines += _md_table(header, body)
    lines += ["", "## Table 2 side by side (ours / paper)", ""]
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
    lines += _md_table(["method", "arena", "time s", "speed m/s", "sharp turns", "clear m"], side)
    lines += _md_targets(targets)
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


# ------------------------------------------------------------------------- dynamic bench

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
    goals: list[tuple[float, float]] = []

    def free(p: tuple[float, float], others: Sequence[tuple[float, float]]) -> bool:
        return all(math.hypot(p[0] - q[0], p[1] - q[1]) >= _MIN_SEP_M for q in others)

    def draw(xlo: float, xhi: float, others: Sequence[tuple[float, float]]) -> tuple[float, float]:
        for _ in range(10_000):
            p = (float(rng.uniform(xlo, xhi)), float(rng.uniform(-3.8, 3.8)))
            if free(p, others):
                return p
        raise RuntimeError("dynamic_scenario: could not place a robot (too many robots?)")

    robots: list[RobotSpec] = []
    for i in range(n_navigated):
        blue = i % 2 == 0
        home, away = ((-5.3, -4.3), (4.3, 5.3)) if blue else ((4.3, 5.3), (-5.3, -4.3))
        s = draw(*home, starts)
        g = draw(*away, goals)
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
    for j in range(k_movers):
        p = draw(-3.0, 3.0, starts)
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


@dataclass(frozen=True)
class DynamicTask:
    k_movers: int
    method: str
    episode: int
    n_navigated: int = DYN_NAVIGATED
    duration_s: float = DYN_DURATION_S

    @property
    def key(self) -> tuple[int, str, int]:
        return (self.k_movers, self.method, self.episode)


def dynamic_record(result: RunResult, task: DynamicTask) -> dict[str, Any]:
    """One dynamic episode: per navigated robot and episode totals (JSON-ready)."""
    ids = {r.id for r in result.robots}
    nav_ids = {r.id for r in result.navigated}
    begins = [e for e in result.events if e.get("type") == "contact" and e.get("kind") == "begin"]
    fouls = m.crash_fouls(begins, ids)
    robots = []
    for r in result.navigated:
        robots.append(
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
        )
    return {
        "k_movers": task.k_movers,
        "method": task.method,
        "episode": task.episode,
        "seed": result.seed,
        "n_navigated": len(nav_ids),
        "time_limit_s": task.duration_s,
        "all_arrived": result.all_arrived,
        "end_time_s": result.end_time_s,
        "robots": robots,
        "fouls_by_navigated": sum(v for k, v in fouls.items() if k in nav_ids),
        "fouls_by_movers": sum(v for k, v in fouls.items() if k not in nav_ids),
        "contact_begins": len(begins),
    }


def run_dynamic_task(task: DynamicTask) -> dict[str, Any]:
    """One dynamic episode (world seed = episode) → its record, with the wall time."""
    from sim.runner import run_inproc

    t0 = time.perf_counter()
    sc = dynamic_scenario(
        task.k_movers,
        task.episode,
        method=task.method,
        n_navigated=task.n_navigated,
        duration_s=task.duration_s,
    )
    result = run_inproc(sc, seed=task.episode)
    rec = dynamic_record(result, task)
    rec["wall_s"] = time.perf_counter() - t0
    return rec


def dynamic_rows(records: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per (method, K), sorted: success rates, collisions, fouls, T/T*."""
    groups: dict[tuple[str, int], list[Mapping[str, Any]]] = {}
    for r in records:
        groups.setdefault((str(r["method"]), int(r["k_movers"])), []).append(r)
    order = {mth: i for i, mth in enumerate(PAPER_METHODS)}
    rows = []
    for (meth, k), recs in sorted(groups.items(), key=lambda kv: (order.get(kv[0][0], 99), kv[0])):
        bots = [b for r in recs for b in r["robots"]]
        n = len(bots)
        ok = sum(1 for b in bots if b["reached"])
        clean = sum(1 for b in bots if b["reached"] and b["collisions"] == 0)
        lo, hi = wilson_interval(ok, n)
        rows.append(
            {
                "method": meth,
                "label": METHOD_LABELS.get(meth, meth),
                "k_movers": k,
                "episodes": len(recs),
                "robot_runs": n,
                "arrived": ok,
                "success": ok / n if n else math.nan,
                "success_ci95": [lo, hi],
                "episode_success": sum(1 for r in recs if r["all_arrived"]) / len(recs),
                "clean_success": clean / n if n else math.nan,
                "collisions_per_run": stat(b["collisions"] for b in bots),
                "static_collisions_per_run": stat(b["static_collisions"] for b in bots),
                "robot_contacts_per_run": stat(b["robot_contacts"] for b in bots),
                "fouls_by_navigated": sum(int(r["fouls_by_navigated"]) for r in recs),
                "fouls_by_movers": sum(int(r["fouls_by_movers"]) for r in recs),
                "t_over_tstar": stat(b["t_over_tstar"] for b in bots if b["reached"]),
                "wall_s_per_episode": stat(r.get("wall_s") for r in recs),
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
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = dynamic_rows(records)
    targets = dynamic_targets(rows)
    meta = dict(meta or {})

    def jrow(r: Mapping[str, Any]) -> dict[str, Any]:
        return {k: (v.to_dict() if isinstance(v, Stat) else v) for k, v in r.items()}

    doc = {
        "benchmark": "dynamic",
        "meta": meta,
        "rows": [jrow(r) for r in rows],
        "targets": [t.to_dict() for t in targets],
    }
    jpath = _write_json(out, doc)
    lines = _md_head("Dynamic benchmark (soccer field, K scripted movers)", meta)
    lines.append(
        "success: navigated-robot runs that arrive within the time limit (Wilson 95 % interval); "
        "all arrived: episodes in which every navigated robot arrives; clean: arrived with no "
        "contact at all. Collisions and contacts per robot run (mean ± sd); crash fouls summed "
        "over all episodes (RoboCup SSL crashing rule). T/T* over arrived runs."
    )
    lines.append("")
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
    lines += _md_table(header, body)
    if targets:
        lines += _md_targets(targets)
    mpath = out / "table.md"
    mpath.write_text("\n".join(lines) + "\n")
    return mpath, jpath


# ---------------------------------------------------------------------------- diagnostics


@dataclass(frozen=True, eq=False)
class Trace:
    """Per control tick of one navigated robot: pose, the command's diagnostics."""

    scenario: str
    method: str
    robot_id: str
    goal: tuple[float, float]
    t_s: FloatArray  # (T,)
    xy: FloatArray  # (T, 2) true position
    yaw: FloatArray  # (T,) true yaw
    heading_error_rad: FloatArray
    f_att: FloatArray
    f_rep: FloatArray
    f_total: FloatArray
    cv_self: FloatArray
    cv_risk: FloatArray
    mode: tuple[str, ...]
    sector: tuple[int | None, ...]
    histograms: FloatArray | None  # (T, n_sectors) body frame, nan rows where none
    arrived_s: float | None


def trace_run(
    scenario: Scenario, method: str | None = None, *, seed: int = 0, robot_id: str | None = None
) -> Trace:
    """Step ``scenario`` like :func:`sim.runner.run_inproc` and keep one robot's diagnostics."""
    from sim.runner import default_planner_factory
    from sim.world import World

    world = World(scenario, seed=seed)
    obs = world.reset(seed=seed)
    navigated = scenario.navigated
    if not navigated:
        raise ValueError(f"{scenario.name}: no navigated robot")
    rid = robot_id or navigated[0].id
    spec = next(r for r in navigated if r.id == rid)
    assert spec.goal is not None
    planners = {
        r.id: default_planner_factory(method or str(r.planner), r, scenario, world.static_map)
        for r in navigated
    }
    dt = scenario.control_dt_s
    n_ticks = round(scenario.duration_s / dt)
    tol = scenario.arrival_tolerance_m
    arrived: dict[str, float] = {}
    zero = (0.0, 0.0, 0.0)
    cols: dict[str, list[Any]] = {
        k: []
        for k in (
            "t",
            "x",
            "y",
            "yaw",
            "he",
            "fa",
            "fr",
            "ft",
            "cv",
            "cvr",
            "mode",
            "sector",
            "hist",
        )
    }
    for _ in range(n_ticks):
        t = world.time_s
        truth = world.truth()
        world.drain_contacts()
        for r in navigated:
            if r.id not in arrived and has_arrived(truth[r.id].x_m, truth[r.id].y_m, r.goal, tol):
                arrived[r.id] = t
        wheels: dict[str, tuple[float, float, float]] = {}
        for r in navigated:
            if r.id in arrived:
                wheels[r.id] = zero
                continue
            o = obs[r.id]
            assert r.goal is not None
            cmd = planners[r.id].step(
                o.ir_ranges_m.tolist(), (o.pose.x_m, o.pose.y_m, o.pose.yaw_rad), r.goal, dt
            )
            w0, w1, w2 = (float(v) for v in cmd.wheel_speeds)
            wheels[r.id] = (w0, w1, w2)
            if r.id == rid:
                d = cmd.diagnostics
                tr = truth[rid]
                cols["t"].append(t)
                cols["x"].append(tr.x_m)
                cols["y"].append(tr.y_m)
                cols["yaw"].append(tr.yaw_rad)
                cols["he"].append(d.heading_error_rad)
                cols["fa"].append(d.f_att)
                cols["fr"].append(d.f_rep)
                cols["ft"].append(d.f_total)
                cols["cv"].append(d.cv_self)
                cols["cvr"].append(d.cv_risk)
                cols["mode"].append(d.mode.value if hasattr(d.mode, "value") else str(d.mode))
                cols["sector"].append(d.sector)
                cols["hist"].append(None if d.histogram is None else np.asarray(d.histogram))
        if len(arrived) == len(navigated):
            break
        obs = world.step(wheels)
    hists = [h for h in cols["hist"] if h is not None]
    hist_arr = None
    if hists:
        width = hists[0].shape[0]
        hist_arr = np.full((len(cols["hist"]), width), np.nan)
        for i, h in enumerate(cols["hist"]):
            if h is not None and h.shape[0] == width:
                hist_arr[i] = h

    def arr(k: str) -> FloatArray:
        return np.asarray(cols[k], dtype=np.float64)

    return Trace(
        scenario=scenario.name,
        method=method or str(spec.planner),
        robot_id=rid,
        goal=(float(spec.goal[0]), float(spec.goal[1])),
        t_s=arr("t"),
        xy=np.stack([arr("x"), arr("y")], axis=1) if cols["x"] else np.zeros((0, 2)),
        yaw=arr("yaw"),
        heading_error_rad=arr("he"),
        f_att=arr("fa"),
        f_rep=arr("fr"),
        f_total=arr("ft"),
        cv_self=arr("cv"),
        cv_risk=arr("cvr"),
        mode=tuple(cols["mode"]),
        sector=tuple(cols["sector"]),
        histograms=hist_arr,
        arrived_s=arrived.get(rid),
    )
