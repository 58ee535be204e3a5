"""Per-robot navigation service: IR + pose + goal in, wheel speeds + status out.

One :class:`NavInstance` per robot; several may share a process (and a session) when asked.
Each instance subscribes ``robot/{id}/ir`` and ``robot/{id}/goal``; it gets the field's
``clock`` from the process's :class:`~services.clock_feed.ClockFeed` (one subscription for every
instance of the process; a subscription of its own when it is given none), and
``robot/{id}/pose`` from the process's peer table (:class:`~services.peers.PeerFeed`, which
receives every robot's pose anyway) when its planner takes peers, else from a subscription of
its own; it runs its planner on every pose (the sim publishes a tick's IR before its
pose) and publishes ``robot/{id}/cmd/wheels`` (tagged with the pose's tick, which is what the
lockstep sim waits for) and ``robot/{id}/nav/status``.  It holds the liveliness token
``alive/nav/{id}`` and answers ``robot/{id}/state``.
"""

from __future__ import annotations

import collections
import dataclasses
import logging
import math
import sys
import threading
import time
from contextlib import ExitStack
from dataclasses import dataclass
from typing import Any

import numpy as np
import zenoh

from pfoa import PlannerProtocol, RobotParams, StaticMap, make_planner
from pfoa.command import Diagnostics
from pfoa.geometry import has_arrived
from pfoa.peers import planner_peer_params, step_with_peers
from schemas import keys
from services.clock_feed import ClockFeed
from services.lifecycle import StopFlag
from services.nav_debug import NavDebugPublisher, debug_message
from services.peers import PeerFeed
from services.safety import SafetyParams, assess
from services.transport import (
    DropCounter,
    ZenohEndpoints,
    alive_tokens,
    declare_decoded_subscriber,
    declare_msgpack_publisher,
    open_session,
    put_msg,
    reply_msg,
)

__all__ = ["NavConfig", "NavInstance", "main"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class NavConfig:
    robots: tuple[str, ...]
    field: str = "field0"
    planner: str | None = None  # None: the robot's planner in the scenario, else "pfoa"
    zenoh: ZenohEndpoints = dataclasses.field(default_factory=ZenohEndpoints)
    goal: tuple[float, float] | None = (
        None  # a fixed goal (one robot only); else from the scenario/goal key
    )
    robot: RobotParams | None = None  # None: from the scenario, else defaults
    scenario_timeout_s: float = 30.0  # how long to wait for the sim's scenario queryable at start
    default_dt_s: float = 0.05
    safety: SafetyParams = dataclasses.field(default_factory=SafetyParams)
    take_over: bool = False  # start even if another nav's token says it serves a robot
    # the planner steps with the measured time between poses, clamped to this range
    min_step_dt_s: float = 0.001
    max_step_dt_s: float = 0.25


class NavInstance:
    """The navigation of one robot: a planner between Zenoh subscriptions and publishers."""

    def __init__(
        self,
        session: zenoh.Session,
        field_name: str,
        robot_id: str,
        planner: PlannerProtocol,
        planner_name: str,
        *,
        goal: tuple[float, float] | None = None,
        default_dt_s: float = 0.05,
        lockstep: bool = False,
        safety: SafetyParams | None = None,
        arrival_tolerance_m: float = 0.15,
        peer_feed: PeerFeed | None = None,
        step_dt_range_s: tuple[float, float] = (0.001, 0.25),
        clock_feed: ClockFeed | None = None,
    ) -> None:
        self.robot_id = robot_id
        self.field = field_name
        self.planner = planner
        self.planner_name = planner_name
        self.drops = DropCounter()
        self._lock = threading.Lock()
        self._goal = goal
        self._ranges = np.full(planner.robot.n_ir, math.inf)
        self._have_ir = False
        self._ir_tick = -1
        self._ir_time_s = -math.inf
        self._safety = safety or SafetyParams()
        self._fault: str | None = None
        self._tolerance_m = arrival_tolerance_m
        self._pending_pose: dict[str, Any] | None = None
        self._lockstep = lockstep
        self._dt_s = default_dt_s
        self._last_time_s: float | None = None
        self._last_tick: int | None = None
        self._step_dt_range_s = step_dt_range_s
        self._steps = 0
        self._step_times_s: collections.deque[float] = collections.deque(maxlen=1000)
        self._last_status: dict[str, Any] = {}
        self._session = session
        # peers (services.peers) only for a planner that takes them; the process's peer table,
        # when it has one, hands every robot its own poses (one pose subscription in the
        # process, not two, and a bad pose counted once: by this robot's nav, not the table)
        self._peers = peer_feed if planner_peer_params(planner) is not None else None
        self._table = peer_feed  # its own drops are published with this robot's (_dropped)
        self._resources = self._declare(session, clock_feed)

    def _declare(self, session: zenoh.Session, clock_feed: ClockFeed | None) -> ExitStack:
        """Declare this robot's publishers, subscriptions, feed registrations, state queryable
        and liveliness token, all or nothing: when one declaration raises, those already made
        are undone (newest first) and the error propagates.  Returns what undoes them all,
        newest first (the token first: the sim sees the nav go before its keys do)."""
        field_name, robot_id = self.field, self.robot_id
        with ExitStack() as made:
            self._wheels_pub = declare_msgpack_publisher(
                session, keys.robot_key(field_name, robot_id, "wheels")
            )
            made.callback(self._wheels_pub.undeclare)
            self._status_pub = declare_msgpack_publisher(
                session, keys.robot_key(field_name, robot_id, "nav_status")
            )
            made.callback(self._status_pub.undeclare)
            self._debug = NavDebugPublisher(session, field_name, robot_id)
            made.callback(self._debug.close)
            subscriptions = [
                (keys.robot_key(field_name, robot_id, "ir"), "ir", self._on_ir),
                (keys.robot_key(field_name, robot_id, "goal"), "goal", self._on_goal),
            ]
            if clock_feed is None:
                subscriptions.append((keys.field_key(field_name, "clock"), "clock", self._on_clock))
            if self._table is None:
                subscriptions.append(
                    (keys.robot_key(field_name, robot_id, "pose"), "pose", self._on_pose)
                )
            name = f"nav {robot_id}"
            for key, kind, handler in subscriptions:
                sub = declare_decoded_subscriber(session, key, kind, handler, self.drops, name=name)
                made.callback(sub.undeclare)
            # before the token: the sim starts once it sees the token
            if clock_feed is not None:
                clock_feed.add(robot_id, self._on_clock, self.drops)
                made.callback(clock_feed.remove, robot_id)
            if self._peers is not None:
                self._peers.add_listener(self._on_peers, self.drops)
                made.callback(self._peers.remove_listener, self._on_peers)
            if self._table is not None:
                self._table.add_own(robot_id, self._on_pose, self.drops)
                made.callback(self._table.remove_own, robot_id)
            state_q = session.declare_queryable(
                keys.robot_key(field_name, robot_id, "robot_state"), self._on_state_query
            )
            made.callback(state_q.undeclare)
            token = session.liveliness().declare_token(keys.alive_key(field_name, "nav", robot_id))
            made.callback(token.undeclare)
            return made.pop_all()

    # -- handlers (Zenoh threads) ------------------------------------------------------------
    def _on_ir(self, key: str, msg: dict[str, Any]) -> None:
        with self._lock:
            self._ranges = np.asarray(msg["ranges_m"], dtype=np.float64)
            self._have_ir = True
            self._ir_tick = int(msg["tick"])
            self._ir_time_s = float(msg["time_s"])
            self._step_pending()

    def _ready(self, tick: int) -> bool:
        """Lockstep: tick ``tick`` may be planned once its IR (and its peers' poses) are here."""
        return self._ir_tick >= tick and (
            self._peers is None or self._peers.ready(self.robot_id, tick)
        )

    def _step_pending(self) -> None:
        pending = self._pending_pose
        if pending is not None and self._ready(int(pending["tick"])):
            self._pending_pose = None
            self._step(pending)

    def _on_peers(self) -> None:
        with self._lock:
            self._step_pending()

    def _on_goal(self, key: str, msg: dict[str, Any]) -> None:
        with self._lock:
            self._goal = (float(msg["x_m"]), float(msg["y_m"]))
        log.info("nav %s: goal (%.2f, %.2f)", self.robot_id, msg["x_m"], msg["y_m"])

    def _on_clock(self, key: str, msg: dict[str, Any]) -> None:
        with self._lock:
            self._dt_s = float(msg["dt_s"])
            self._lockstep = msg["mode"] == "lockstep"

    def _on_pose(self, key: str, msg: dict[str, Any]) -> None:
        """Plan on every pose.  In lockstep, tick k's pose waits for tick k's IR: the two arrive
        on separate subscriber threads, so their order is not guaranteed."""
        with self._lock:
            if self._lockstep and not self._ready(int(msg["tick"])):
                self._pending_pose = msg
                return
            self._pending_pose = None
            self._step(msg)

    def _step(self, msg: dict[str, Any]) -> None:
        """One planner step for a pose message (called with the lock held)."""
        t_start = time.perf_counter()
        self._plan(msg)
        self._step_times_s.append(time.perf_counter() - t_start)

    def _plan(self, msg: dict[str, Any]) -> None:
        tick, t = int(msg["tick"]), float(msg["time_s"])
        pose = (float(msg["x_m"]), float(msg["y_m"]), float(msg["yaw_rad"]))
        goal = self._goal
        wheels = (0.0, 0.0, 0.0)
        status: dict[str, Any] = {"mode": "stopped", "sector": None}
        diag = None
        if goal is None:
            status["mode"] = "no-goal"
        elif not self._have_ir:
            status["mode"] = "no-ir"
        else:
            wheels, diag = self._command(msg, pose, goal, status)
        self._last_time_s, self._last_tick = t, tick
        self._steps += 1
        reached = has_arrived(pose[0], pose[1], goal, self._tolerance_m)
        status.update(
            tick=tick,
            time_s=t,
            robot=self.robot_id,
            planner=self.planner_name,
            cv_self=_finite_or_none(diag.cv_self if diag else math.nan),
            cv_risk=_finite_or_none(diag.cv_risk if diag else math.nan),
            heading_error_rad=_finite_or_zero(diag.heading_error_rad if diag else 0.0),
            f_att=_finite_or_zero(diag.f_att if diag else 0.0),
            f_rep=_finite_or_zero(diag.f_rep if diag else 0.0),
            f_total=_finite_or_zero(diag.f_total if diag else 0.0),
            reached=bool(reached),
            dropped=self._dropped(),
        )
        self._last_status = status
        # the command first, and on its own: diagnostics that fail to publish never stop it
        put_msg(
            self._wheels_pub,
            "wheels",
            {
                "tick": tick,
                "time_s": t,
                "wheel_speeds_radps": list(wheels),
                "cv_self": status["cv_self"],
            },
        )
        if self._status_pub.matching_status.matching:  # nobody listening: skip the encode
            try:
                put_msg(self._status_pub, "nav_status", status)
            except Exception as exc:
                self.drops.add("nav_status: not published")
                log.warning("nav %s: nav/status not published: %s", self.robot_id, exc)
        # after the command: a viewer's look does not delay the lockstep tick
        self._debug.maybe_publish(t, lambda: self._debug_view(tick, t, pose, goal, status, diag))

    def _command(
        self,
        msg: dict[str, Any],
        pose: tuple[float, float, float],
        goal: tuple[float, float],
        status: dict[str, Any],
    ) -> tuple[tuple[float, float, float], Diagnostics | None]:
        """The planner's wheel speeds for this pose, scaled by the safety verdict, and the
        step's diagnostics (``None`` when the planner rejected its input: the wheels stop).
        Writes the step's mode and sector into ``status``."""
        tick, t = int(msg["tick"]), float(msg["time_s"])
        try:
            dt = step_dt_s(
                self._last_time_s, self._last_tick, t, tick, self._dt_s, self._step_dt_range_s
            )
            peers = None if self._peers is None else self._peers.peers_for(self.robot_id, t)
            cmd = step_with_peers(self.planner, self._ranges, pose, goal, dt, peers)
        except ValueError as exc:
            self.drops.add("planner: invalid input")
            log.warning("nav %s: planner rejected input: %s", self.robot_id, exc)
            return (0.0, 0.0, 0.0), None
        diag = cmd.diagnostics
        status["mode"] = diag.mode.value
        status["sector"] = diag.sector
        verdict = assess(self._safety, t, self._ir_time_s, msg["cov"])
        scale = verdict.scale
        w = cmd.wheel_speeds
        wheels = (w[0] * scale, w[1] * scale, w[2] * scale)
        if verdict.mode is not None:
            status["mode"] = verdict.mode
            if verdict.mode != self._fault:
                log.warning(
                    "nav %s: %s (IR age %.2f s, position σ %.2f m)",
                    self.robot_id,
                    verdict.mode,
                    verdict.ir_age_s,
                    verdict.position_sigma_m,
                )
        self._fault = verdict.mode
        return wheels, diag

    def _on_state_query(self, query: zenoh.Query) -> None:
        with self._lock:
            state = {
                "source": "nav",
                "robot": self.robot_id,
                "planner": self.planner_name,
                "goal": list(self._goal) if self._goal else None,
                "steps": self._steps,
                "step_time_us": _percentiles_us(self._step_times_s),
                "dropped": self._dropped(),
                "status": dict(self._last_status),
            }
        try:
            reply_msg(
                query, "state", state, keys.robot_key(self.field, self.robot_id, "robot_state")
            )
        except Exception:
            log.exception("nav %s: state reply failed", self.robot_id)

    def _dropped(self) -> dict[str, int]:
        """This robot's drop counts, and the process's peer table's (reasons beginning
        ``peer table: ``, the same in every robot of the process): nothing is counted where
        nobody can read it."""
        own = self.drops.snapshot()
        return own if self._table is None else {**own, **self._table.table_drops()}

    def close(self) -> None:
        """Undo every declaration and registration, newest first (a second call does nothing)."""
        self._resources.close()

    def _debug_view(
        self, tick: int, t: float, pose: Any, goal: Any, status: dict[str, Any], diag: Any
    ) -> dict[str, Any]:
        """``nav/debug`` (services.nav_debug): built only while someone looks."""
        name, rid = self.planner_name, self.robot_id
        return debug_message(self.planner, name, rid, tick, t, pose, goal, status["mode"], diag)


def step_dt_s(
    last_time_s: float | None,
    last_tick: int | None,
    time_s: float,
    tick: int,
    tick_dt_s: float,
    clamp_s: tuple[float, float],
) -> float:
    """The time step the planner integrates over: the measured time since the previous pose,
    clamped to ``clamp_s``; the tick period for the first pose.

    A pose on the tick grid (n ticks after the previous one, ``n·tick_dt_s`` later up to
    rounding) gets exactly ``n·tick_dt_s``, so a simulated match steps with the tick period,
    bit for bit, as the in-process runner does.
    """
    if last_time_s is None or last_tick is None:
        return tick_dt_s
    measured = time_s - last_time_s
    n = tick - last_tick
    if n > 0 and abs(measured - n * tick_dt_s) <= 1e-6 * max(1.0, abs(time_s)):
        measured = n * tick_dt_s
    lo, hi = clamp_s
    return min(max(measured, lo), hi)


def _percentiles_us(samples: collections.deque[float]) -> dict[str, float] | None:
    """Median and p99 (µs) of the recent step times: planner + encode + put, per pose."""
    if not samples:
        return None
    a = np.asarray(samples) * 1e6
    return {"median": float(np.median(a)), "p99": float(np.percentile(a, 99)), "n": len(a)}


def _finite_or_zero(x: float) -> float:
    return float(x) if math.isfinite(x) else 0.0


def _finite_or_none(x: float) -> float | None:
    """nav/status carries finite floats; an undefined value (NaN) travels as nil."""
    return float(x) if math.isfinite(x) else None


def fetch_scenario(
    session: zenoh.Session, field_name: str, timeout_s: float
) -> dict[str, Any] | None:
    """Ask the sim's ``scenario`` queryable (goals, planners, robot params, static map).

    Retries until ``timeout_s`` has passed: a nav service may start before the simulator.
    """
    import schemas

    key = keys.field_key(field_name, "scenario")
    deadline = time.monotonic() + max(0.0, timeout_s)
    while True:
        remaining = deadline - time.monotonic()
        for reply in session.get(key, timeout=max(0.1, min(1.0, remaining))):
            if reply.ok is None:
                continue
            try:
                return schemas.decode("scenario", reply.ok.payload.to_bytes())
            except schemas.SchemaError as exc:
                log.warning("scenario reply rejected: %s", exc)
        if time.monotonic() >= deadline:
            return None
        time.sleep(0.2)


def _robot_params(info: dict[str, Any] | None) -> RobotParams:
    if not info or "robot_params" not in info:
        return RobotParams()
    rp = dict(info["robot_params"])
    if "wheel_angles_rad" in rp:
        rp["wheel_angles_rad"] = tuple(rp["wheel_angles_rad"])
    return RobotParams(**rp)


def _static_map(info: dict[str, Any] | None) -> StaticMap | None:
    if not info or "static_map" not in info:
        return None
    sm = info["static_map"]
    return StaticMap.build(segments=sm.get("segments", ()), circles=sm.get("circles", ()))


def build_instances(
    session: zenoh.Session, config: NavConfig, feeds: list[PeerFeed | ClockFeed]
) -> list[NavInstance]:
    """One instance per robot of ``config``, one :class:`ClockFeed` for them all and, when a
    planner takes peers, one :class:`PeerFeed` for them all; the feeds are appended to
    ``feeds``, which the caller closes after the instances.  All or nothing: when one instance
    cannot be built, those already built and the feeds are closed and the error propagates."""
    info = fetch_scenario(session, config.field, config.scenario_timeout_s)
    robots_info = {r["id"]: r for r in (info or {}).get("robots", [])}
    robot = config.robot or _robot_params(info)
    world_map = _static_map(info)
    planners = {}
    for rid in config.robots:
        rinfo = robots_info.get(rid, {})
        name = config.planner or rinfo.get("planner") or "pfoa"
        planners[rid] = (
            name,
            make_planner(
                name,
                robot=robot,
                world_map=world_map,
                paper_mode=bool((info or {}).get("paper_mode", False)),
            ),
        )
    feed = _peer_feed(session, config, info, robot, [p for _, p in planners.values()])
    made: list[PeerFeed | ClockFeed] = [] if feed is None else [feed]
    out: list[NavInstance] = []
    try:
        clock = ClockFeed(session, config.field)
        made.append(clock)
        for rid in config.robots:
            out.append(_instance(session, config, info, rid, planners[rid], feed, clock))
    except BaseException:
        # all or nothing: the instances already built, then the feeds, are closed (newest
        # first, each even when another's close fails); the build's error is what propagates
        try:
            with ExitStack() as undo:
                for closable in [*made, *out]:
                    undo.callback(closable.close)
        except Exception:
            log.exception("nav: closing what was built after a failed build")
        raise
    feeds += made
    return out


def _instance(
    session: zenoh.Session,
    config: NavConfig,
    info: dict[str, Any] | None,
    rid: str,
    planner: tuple[str, PlannerProtocol],
    feed: PeerFeed | None,
    clock: ClockFeed | None,
) -> NavInstance:
    """``rid``'s instance (``build_instances``): its goal and timing from the scenario
    ``info`` (none: the config's)."""
    name, goal = planner[0], config.goal
    rinfo = next((r for r in (info or {}).get("robots", []) if r["id"] == rid), {})
    if goal is None and rinfo.get("goal") is not None:
        goal = (float(rinfo["goal"][0]), float(rinfo["goal"][1]))
    inst = NavInstance(
        session,
        config.field,
        rid,
        planner[1],
        name,
        goal=goal,
        default_dt_s=float((info or {}).get("control_dt_s") or config.default_dt_s),
        lockstep=(info or {}).get("timing") == "lockstep",
        safety=config.safety,
        arrival_tolerance_m=float((info or {}).get("arrival_tolerance_m") or 0.15),
        peer_feed=feed,
        step_dt_range_s=(config.min_step_dt_s, config.max_step_dt_s),
        clock_feed=clock,
    )
    log.info("nav %s: planner %s, goal %s", rid, name, goal)
    return inst


def _peer_feed(
    session: zenoh.Session,
    config: NavConfig,
    info: dict[str, Any] | None,
    robot: RobotParams,
    planners: list[PlannerProtocol],
) -> PeerFeed | None:
    """The peers' subscription, when one of ``planners`` takes peers: the scenario's scripted
    robots are not peers; in lockstep its navigated robots are the ones to wait for."""
    params = [pp for pp in map(planner_peer_params, planners) if pp is not None]
    if not params:
        return None
    robots = (info or {}).get("robots", [])
    return PeerFeed(
        session,
        config.field,
        radius_m=robot.radius_m,
        params=params[0],
        scripted=[r["id"] for r in robots if not r.get("navigated")],
        expected=[r["id"] for r in robots if r.get("navigated")],
    )


def main(config: NavConfig, stop: StopFlag | None = None) -> int:
    if not config.robots:
        raise ValueError("nav needs at least one robot id")
    if config.goal is not None and len(config.robots) != 1:
        raise ValueError("a fixed --goal applies to one robot only")
    for rid in config.robots:
        keys.robot_key(config.field, rid, "ir")  # validates the id
    stop = stop or StopFlag()
    with open_session(config.zenoh, "nav") as session:
        served = alive_tokens(
            session, [keys.alive_key(config.field, "nav", r) for r in config.robots]
        )
        if served and not config.take_over:
            print(
                f"nav: {', '.join(k.rsplit('/', 1)[-1] for k in served)} already served by another "
                f"nav on {config.field} ({', '.join(served)}); not starting (--take-over to start "
                "anyway)",
                file=sys.stderr,
                flush=True,
            )
            return 3
        if served:
            log.warning("nav: taking over %s", ", ".join(served))
        feeds: list[PeerFeed | ClockFeed] = []
        instances = build_instances(session, config, feeds)
        # from here on, whatever raises (the ready line too): the instances, then the feeds,
        # each newest first, are closed; every close runs even when another raises (the error
        # propagates once all have run)
        with ExitStack() as undo:
            for closable in [*feeds, *instances]:
                undo.callback(closable.close)
            print(f"nav ready: {', '.join(config.robots)}", flush=True)
            while not stop.wait(0.5):
                pass
    return 0
