"""Record a run tick by tick from true state and turn it into a :class:`RunResult`.

The in-process runner and the Zenoh sim service feed the same :class:`Recorder`, so both write
the same ``results.json`` for the same scenario and seed.  Per control tick k, call::

    recorder.record(k, time_s, world.truth(), contacts_of_tick_k, cv_self_of_tick_k)

where ``cv_self`` maps a robot id to the CV_self of the command computed from tick k's sensors.
Arrival (docs/referee.md) is decided here from truth: the first recorded tick at which a navigated
robot's centre is within ``scenario.arrival_tolerance_m`` of its goal (:func:`has_arrived`).

A robot's metrics cover its active window: from tick 0 to its arrival (inclusive), or the whole
run when it never arrives.  When the scenario holds arrived robots
(``Scenario.holds_after_arrival``) its safety metrics — clearances, contacts, fouls — cover the
whole run: a held robot still moves (it gives way to the others).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np
import numpy.typing as npt

from pfoa.geometry import has_arrived  # the arrival test (one copy, in pfoa); re-exported
from sim import metrics as m
from sim.scenario import RobotSpec, Scenario

__all__ = [
    "RESULTS_VERSION",
    "Recorder",
    "RobotResult",
    "RunResult",
    "Trajectory",
    "has_arrived",
    "scenario_graph",
]

FloatArray = npt.NDArray[np.float64]
RESULTS_VERSION = 1
_STATE_FIELDS = ("x_m", "y_m", "yaw_rad", "vx_mps", "vy_mps", "omega_radps")


def scenario_graph(scenario: Scenario) -> m.VisibilityGraph:
    """The visibility graph for L* (obstacles grown by robot radius + 0.05 m)."""
    return m.VisibilityGraph.build(
        scenario.obstacles, scenario.field, scenario.robot.radius_m + m.INFLATION_MARGIN_M
    )


@dataclass(frozen=True)
class RobotResult:
    """One robot's line in ``results.json`` (``None`` where a metric does not apply)."""

    id: str
    team: str
    navigated: bool
    planner: str | None
    reached: bool | None  # None for scripted movers
    time_s: float | None  # arrival time
    arrival_tick: int | None
    path_length_m: float
    mean_speed_mps: float | None
    sharp_turns: int
    angle_over_length_radpm: float | None
    min_clearance_m: float | None  # robot surface to static obstacle surface (not walls)
    min_wall_clearance_m: float | None  # robot surface to the field boundary
    min_robot_clearance_m: float | None  # surface to surface, nearest other robot
    collisions: int  # contact begins of any kind
    static_collisions: int  # with a wall or an obstacle
    robot_contacts: int  # with another robot
    crash_fouls: int  # RoboCup SSL crashing rule (docs/referee.md)
    mean_cv: float | None  # mean CV_self (eq. 9) over the recorded commands
    final_distance_m: float | None  # centre to goal at the end of the window
    l_star_m: float | None
    t_star_s: float | None
    t_over_tstar: float | None
    l_over_lstar: float | None

    def to_dict(self) -> dict[str, Any]:
        return {k: _json_value(v) for k, v in asdict(self).items()}

    @staticmethod
    def from_dict(d: Mapping[str, Any]) -> RobotResult:
        kwargs: dict[str, Any] = {f.name: d.get(f.name) for f in fields(RobotResult)}
        return RobotResult(**kwargs)


@dataclass(frozen=True, eq=False)
class Trajectory:
    """True state per recorded tick: ``state[k, i]`` = x, y, yaw, vx, vy, ω of robot i."""

    robot_ids: tuple[str, ...]
    tick: npt.NDArray[np.int64]  # (T,)
    t_s: FloatArray  # (T,)
    state: FloatArray  # (T, N, 6)
    cv_self: FloatArray  # (T, N), nan where no command / no value
    wheel_speeds_radps: FloatArray  # (T, N, 3) commanded, nan where not given
    goals: FloatArray  # (N, 2), nan for robots without a goal

    def arrays(self) -> dict[str, npt.NDArray[Any]]:
        """The arrays written to ``trajectory.npz``."""
        return {
            "robot_ids": np.asarray(self.robot_ids, dtype=str),
            "tick": self.tick,
            "t_s": self.t_s,
            "x_m": self.state[:, :, 0],
            "y_m": self.state[:, :, 1],
            "yaw_rad": self.state[:, :, 2],
            "vx_mps": self.state[:, :, 3],
            "vy_mps": self.state[:, :, 4],
            "omega_radps": self.state[:, :, 5],
            "cv_self": self.cv_self,
            "wheel_speeds_radps": self.wheel_speeds_radps,
            "goals_m": self.goals,
        }

    @staticmethod
    def from_arrays(a: Mapping[str, npt.NDArray[Any]]) -> Trajectory:
        state = np.stack([a[k] for k in _STATE_FIELDS], axis=2)
        return Trajectory(
            robot_ids=tuple(str(s) for s in a["robot_ids"]),
            tick=np.asarray(a["tick"], dtype=np.int64),
            t_s=np.asarray(a["t_s"], dtype=np.float64),
            state=state,
            cv_self=np.asarray(a["cv_self"], dtype=np.float64),
            wheel_speeds_radps=np.asarray(a["wheel_speeds_radps"], dtype=np.float64),
            goals=np.asarray(a["goals_m"], dtype=np.float64),
        )


@dataclass(frozen=True, eq=False)
class RunResult:
    """A finished run: what ``results.json`` holds, plus the trajectory."""

    scenario: str
    seed: int
    planner: str | None  # the override, else the navigated robots' common planner, else "mixed"
    duration_s: float  # the scenario's time limit
    end_time_s: float  # sim time of the last recorded tick
    ticks: int  # recorded ticks
    robots: tuple[RobotResult, ...]
    events: tuple[dict[str, Any], ...]
    trajectory: Trajectory | None = None

    @property
    def navigated(self) -> tuple[RobotResult, ...]:
        return tuple(r for r in self.robots if r.navigated)

    @property
    def all_arrived(self) -> bool:
        return all(r.reached for r in self.navigated)

    def robot(self, robot_id: str) -> RobotResult:
        for r in self.robots:
            if r.id == robot_id:
                return r
        raise KeyError(robot_id)

    def to_dict(self) -> dict[str, Any]:
        """The content of ``results.json`` (JSON-ready: non-finite numbers become null)."""
        nav = self.navigated
        return {
            "version": RESULTS_VERSION,
            "scenario": self.scenario,
            "seed": self.seed,
            "planner": self.planner,
            "duration_s": self.duration_s,
            "end_time_s": _json_value(self.end_time_s),
            "ticks": self.ticks,
            "all_arrived": self.all_arrived,
            "n_navigated": len(nav),
            "n_arrived": sum(1 for r in nav if r.reached),
            "robots": [r.to_dict() for r in self.robots],
            "events": [_json_value(e) for e in self.events],
        }

    @staticmethod
    def from_dict(d: Mapping[str, Any], trajectory: Trajectory | None = None) -> RunResult:
        return RunResult(
            scenario=str(d["scenario"]),
            seed=int(d["seed"]),
            planner=d.get("planner"),
            duration_s=float(d["duration_s"]),
            end_time_s=float(d["end_time_s"]) if d.get("end_time_s") is not None else math.nan,
            ticks=int(d["ticks"]),
            robots=tuple(RobotResult.from_dict(r) for r in d["robots"]),
            events=tuple(d.get("events", ())),
            trajectory=trajectory,
        )


def _json_value(v: Any) -> Any:
    if isinstance(v, bool) or v is None or isinstance(v, str | int):
        return v
    if isinstance(v, float | np.floating):
        f = float(v)
        return f if math.isfinite(f) else None
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, Mapping):
        return {str(k): _json_value(x) for k, x in v.items()}
    if isinstance(v, list | tuple | np.ndarray):
        return [_json_value(x) for x in v]
    return v


def _field(obj: Any, name: str) -> Any:
    return obj[name] if isinstance(obj, Mapping) else getattr(obj, name)


def _contact_dict(c: Any) -> dict[str, Any]:
    if isinstance(c, Mapping):
        return dict(c)
    to_dict = getattr(c, "to_dict", None)
    if to_dict is None:
        raise TypeError(f"a contact event must be a mapping or have to_dict(), got {c!r}")
    out: dict[str, Any] = to_dict()
    return out


class Recorder:
    """Collects true state, contacts and CV_self per tick; :meth:`finish` gives the result."""

    def __init__(
        self,
        scenario: Scenario,
        *,
        seed: int,
        planner: str | None = None,
        graph: m.VisibilityGraph | None = None,
    ) -> None:
        """``graph``: a prebuilt :func:`scenario_graph` to reuse across runs (built if None)."""
        self.scenario = scenario
        self._graph = graph
        self.seed = int(seed)
        self.planner_override = planner
        self._ids = scenario.robot_ids
        self._index = {rid: i for i, rid in enumerate(self._ids)}
        self._specs: dict[str, RobotSpec] = {r.id: r for r in scenario.robots}
        self._ticks: list[int] = []
        self._times: list[float] = []
        self._states: list[FloatArray] = []
        self._cvs: list[FloatArray] = []
        self._wheels: list[FloatArray] = []
        self._events: list[dict[str, Any]] = []
        self._contacts: list[tuple[int, dict[str, Any]]] = []  # (tick, event)
        self._arrival: dict[str, tuple[int, float]] = {}

    # ---------------------------------------------------------------------------------- feed

    def record(
        self,
        tick: int,
        time_s: float,
        truth: Mapping[str, Any] | Iterable[Any],
        contacts: Iterable[Any] = (),
        cv_self: Mapping[str, float] | None = None,
        wheels: Mapping[str, Sequence[float]] | None = None,
    ) -> None:
        """One control tick: true state of every robot (a mapping id → TruthState or dict, or
        a list of dicts with ``id`` as in the ``truth`` message), the contact events drained
        this tick, CV_self and commanded wheel speeds per robot (optional)."""
        n = len(self._ids)
        index = self._index
        # built as Python lists and made arrays once (the same float64 values as filling
        # arrays of NaN element by element; NaN is NaN's one bit pattern either way)
        rows: list[list[float] | None] = [None] * n
        items = (
            truth.items() if isinstance(truth, Mapping) else ((_field(t, "id"), t) for t in truth)
        )
        for rid, st in items:
            i = index.get(str(rid))
            if i is None:
                continue
            rows[i] = [float(_field(st, f)) for f in _STATE_FIELDS]
        missing = [self._ids[i] for i, r in enumerate(rows) if r is None or math.isnan(r[0])]
        if missing:
            raise ValueError(f"tick {tick}: no true state for {', '.join(missing)}")
        row = np.array(rows, dtype=np.float64)
        cv_l = [math.nan] * n
        for rid, v in (cv_self or {}).items():
            j = index.get(rid)
            if j is not None and v is not None:
                cv_l[j] = float(v)
        cv = np.array(cv_l, dtype=np.float64)
        wh_l = [[math.nan] * 3 for _ in range(n)]
        for rid, w in (wheels or {}).items():
            j = index.get(rid)
            if j is not None:
                if isinstance(w, tuple | list) and len(w) == 3:
                    wh_l[j] = [float(w[0]), float(w[1]), float(w[2])]
                else:
                    wh_l[j] = np.asarray(w, dtype=np.float64).reshape(3).tolist()
        wh = np.array(wh_l, dtype=np.float64)
        self._ticks.append(int(tick))
        self._times.append(float(time_s))
        self._states.append(row)
        self._cvs.append(cv)
        self._wheels.append(wh)
        for c in contacts:
            d = _contact_dict(c)
            self._contacts.append((int(tick), d))
            self._events.append({"type": "contact", **d})
        tol = self.scenario.arrival_tolerance_m
        for spec in self.scenario.navigated:
            if spec.id in self._arrival:
                continue
            i = self._index[spec.id]
            if has_arrived(row[i, 0], row[i, 1], spec.goal, tol):
                self._arrival[spec.id] = (int(tick), float(time_s))
                self._events.append(
                    {
                        "type": "arrival",
                        "robot": spec.id,
                        "tick": int(tick),
                        "time_s": float(time_s),
                    }
                )

    def arrived(self, robot_id: str) -> bool:
        return robot_id in self._arrival

    @property
    def all_arrived(self) -> bool:
        return all(r.id in self._arrival for r in self.scenario.navigated)

    @property
    def ticks_recorded(self) -> int:
        return len(self._ticks)

    # -------------------------------------------------------------------------------- result

    def trajectory(self) -> Trajectory:
        n = len(self._ids)
        goals = np.full((n, 2), np.nan)
        for i, rid in enumerate(self._ids):
            g = self._specs[rid].goal
            if g is not None:
                goals[i] = g
        return Trajectory(
            robot_ids=self._ids,
            tick=np.asarray(self._ticks, dtype=np.int64),
            t_s=np.asarray(self._times, dtype=np.float64),
            state=np.stack(self._states) if self._states else np.zeros((0, n, 6)),
            cv_self=np.stack(self._cvs) if self._cvs else np.zeros((0, n)),
            wheel_speeds_radps=np.stack(self._wheels) if self._wheels else np.zeros((0, n, 3)),
            goals=goals,
        )

    def finish(self) -> RunResult:
        """Compute every robot's metrics (docs/outputs.md) and return the run's result."""
        sc = self.scenario
        traj = self.trajectory()
        radius = sc.robot.radius_m
        vmax = m.max_speed_mps(sc.robot)
        graph = self._graph
        if graph is None and sc.navigated:
            graph = scenario_graph(sc)
        robot_clear = m.robot_clearance_m(traj.state[:, :, 0:2], radius) if traj.t_s.size else None
        robots = []
        for i, rid in enumerate(self._ids):
            spec = self._specs[rid]
            robots.append(self._robot_result(i, spec, traj, robot_clear, graph, vmax))
        return RunResult(
            scenario=sc.name,
            seed=self.seed,
            planner=self._planner_label(),
            duration_s=sc.duration_s,
            end_time_s=float(traj.t_s[-1]) if traj.t_s.size else 0.0,
            ticks=len(self._ticks),
            robots=tuple(robots),
            events=tuple(self._events),
            trajectory=traj,
        )

    result = finish

    def _planner_label(self) -> str | None:
        if self.planner_override is not None:
            return self.planner_override
        names = {r.planner for r in self.scenario.navigated}
        if not names:
            return None
        return names.pop() if len(names) == 1 else "mixed"

    def _robot_result(
        self,
        i: int,
        spec: RobotSpec,
        traj: Trajectory,
        robot_clear: FloatArray | None,
        graph: m.VisibilityGraph | None,
        vmax: float,
    ) -> RobotResult:
        sc = self.scenario
        radius = sc.robot.radius_m
        arrival = self._arrival.get(spec.id)
        end = len(self._ticks)
        if arrival is not None:
            end = self._ticks.index(arrival[0]) + 1
        t = traj.t_s[:end]
        st = traj.state[:end, i]
        xy, vxy = st[:, 0:2], st[:, 3:5]
        L = m.path_length_m(t, vxy)
        span = float(t[-1] - t[0]) if t.size else 0.0
        reached = arrival is not None if spec.navigated else None
        travel = arrival[1] if arrival is not None else None
        denom = travel if travel is not None else span
        mean_speed = L / denom if denom and denom > 0.0 else None
        # the safety metrics (clearances, contacts): to the arrival, or to the run's end for a
        # robot held after it (it still moves, giving way)
        safe = len(self._ticks) if spec.navigated and sc.holds_after_arrival else end
        sxy = traj.state[:safe, i, 0:2]
        clear = m.obstacle_clearance_m(sxy, sc.obstacles) - radius if safe else np.zeros(0)
        wall = m.wall_clearance_m(sxy, sc.field) - radius if safe else np.zeros(0)
        rc = robot_clear[:safe, i] if robot_clear is not None else np.zeros(0)
        last_tick = self._ticks[safe - 1] if safe else 0
        begins = [
            d
            for tk, d in self._contacts
            if tk <= last_tick and d.get("kind") == "begin" and spec.id in (d.get("a"), d.get("b"))
        ]
        robot_ids = set(self._ids)
        robot_contacts = sum(
            1 for d in begins if d.get("a") in robot_ids and d.get("b") in robot_ids
        )
        fouls = m.crash_fouls(begins, robot_ids).get(spec.id, 0)
        cvs = traj.cv_self[:end, i]
        cvs = cvs[np.isfinite(cvs)]
        l_star = t_star = t_ratio = l_ratio = final = None
        if spec.goal is not None and t.size:
            final = float(math.hypot(xy[-1, 0] - spec.goal[0], xy[-1, 1] - spec.goal[1]))
        if spec.navigated and graph is not None and spec.goal is not None:
            l_star, _ = graph.shortest_path(spec.start[:2], spec.goal)
            if math.isfinite(l_star):
                t_star = l_star / vmax
                if travel is not None and l_star > 0.0:
                    t_ratio = travel / t_star
                    l_ratio = L / l_star
        return RobotResult(
            id=spec.id,
            team=spec.team,
            navigated=spec.navigated,
            planner=(self.planner_override or spec.planner) if spec.navigated else None,
            reached=reached,
            time_s=travel,
            arrival_tick=arrival[0] if arrival is not None else None,
            path_length_m=L,
            mean_speed_mps=mean_speed,
            sharp_turns=m.sharp_turns(t, vxy),
            angle_over_length_radpm=_none_if_nan(m.angle_over_length(t, vxy, L)),
            min_clearance_m=_min_or_none(clear),
            min_wall_clearance_m=_min_or_none(wall) if sc.field.walls else None,
            min_robot_clearance_m=_min_or_none(rc),
            collisions=len(begins),
            static_collisions=len(begins) - robot_contacts,
            robot_contacts=robot_contacts,
            crash_fouls=fouls,
            mean_cv=float(np.mean(cvs)) if cvs.size else None,
            final_distance_m=final,
            l_star_m=l_star if l_star is not None and math.isfinite(l_star) else None,
            t_star_s=t_star,
            t_over_tstar=t_ratio,
            l_over_lstar=l_ratio,
        )


def _min_or_none(a: FloatArray) -> float | None:
    if a.size == 0:
        return None
    v = float(np.min(a))
    return v if math.isfinite(v) else None


def _none_if_nan(v: float) -> float | None:
    return v if math.isfinite(v) else None
