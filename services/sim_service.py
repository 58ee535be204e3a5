"""The field simulator as a Zenoh service.

Hosts a :class:`sim.world.World` and runs the tick loop of :mod:`sim.loop` — the one the
in-process runner runs — with Zenoh at both ends: every control tick the
:class:`services.sim_publish.FieldPublisher` observer publishes each robot's ``imu``, ``gps``
(when a fix is due), ``ir`` and ``pose`` (pose last — it is what triggers navigation), the
field's ``clock``, ``truth`` and ``contacts``; the command source applies the ``cmd/wheels`` it
receives (:mod:`services.sim_commands`).

Timing (docs/architecture.md):

- lockstep (:class:`~services.sim_commands.LockstepSource`): after publishing tick k it waits
  (bounded) for tick k's command of every navigated robot the loop asks for (not arrived, or
  every one when the scenario holds arrived robots, :mod:`sim.loop`); a late robot is
  counted and its last command held.  Same scenario and seed → the same results as the
  in-process runner.
- realtime (:class:`~services.sim_commands.RealtimeSource`): wall-clock ticks; a robot whose
  latest command is older than ``watchdog_s`` is stopped.

Queryables: ``scenario``, ``robot/{id}/state`` (source "sim": the robot's
:class:`~services.sim_commands.RobotCounters`), ``log/contacts?since=SEQ`` and
``log/truth?since=TICK`` (bounded logs for catch-up).  Liveliness: ``alive/sim/{match_id}``.
"""

from __future__ import annotations

import collections
import dataclasses
import json
import logging
import sys
import threading
import time
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import msgpack
import zenoh

import schemas
from schemas import keys
from services.lifecycle import StopFlag
from services.sim_commands import CommandInbox, LockstepSource, RealtimeSource, SimCounters
from services.sim_publish import FieldPublisher
from services.transport import (
    DropCounter,
    ZenohEndpoints,
    alive_tokens,
    declare_decoded_subscriber,
    open_session,
    put_msg,
    reply_msg,
    wait_matching,
)
from sim.loop import Observer, ProgressObserver, RecorderObserver, TickLoop, n_ticks
from sim.scenario import Scenario

__all__ = ["SimServiceConfig", "main", "scenario_info"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SimServiceConfig:
    scenario: Scenario
    seed: int = 0
    field: str = "field0"
    match_id: str = "match"
    zenoh: ZenohEndpoints = dataclasses.field(default_factory=ZenohEndpoints)
    mode: Literal["lockstep", "realtime"] | None = None  # None: the scenario's timing
    planner: str | None = None  # recorded in results (the nav services choose their planner)
    wait_for_nav_s: float = 60.0  # before tick 0: wait for every navigated robot's nav token
    wait_for: tuple[str, ...] = ()  # extra liveliness tokens to wait for, e.g. ("referee/*",)
    command_timeout_s: float = 2.0  # lockstep: bounded wait for one tick's commands
    watchdog_s: float = 0.25  # realtime: stop a robot without a fresh command
    realtime_factor: float = 1.0  # realtime: sim seconds per wall second
    log_capacity: int = 200_000  # bounded catch-up logs (contact events, truth ticks)
    log_reply_limit: int = 5_000  # most items in one log reply
    out_dir: Path | None = None
    progress: bool = False
    linger_s: float = 0.5  # keep answering queries this long after the last tick
    stop_when_done: bool = True  # end when every navigated robot has arrived


def scenario_info(sc: Scenario, world: Any, cfg: SimServiceConfig) -> dict[str, Any]:
    """What ``soccer/{field}/scenario`` answers: enough for nav to plan and a viewer to draw."""
    sm = world.static_map
    return {
        "name": sc.name,
        "description": sc.description,
        "match_id": cfg.match_id,
        "seed": cfg.seed,
        "timing": cfg.mode or sc.timing,
        "control_dt_s": sc.control_dt_s,
        "duration_s": sc.duration_s,
        "arrival_tolerance_m": sc.arrival_tolerance_m,
        "paper_mode": sc.paper_mode,
        "field": dataclasses.asdict(sc.field),
        "robots": [
            {
                "id": r.id,
                "team": r.team,
                "start": list(r.start),
                "goal": list(r.goal) if r.goal is not None else None,
                "planner": r.planner if r.navigated else None,
                "navigated": r.navigated,
            }
            for r in sc.robots
        ],
        "robot_params": {
            k: (list(v) if isinstance(v, tuple) else v)
            for k, v in dataclasses.asdict(sc.robot).items()
        },
        "static_map": {
            "segments": sm.segments.tolist(),
            "circles": sm.circles.tolist(),
        },
    }


class _Logs:
    """Bounded catch-up logs: contact events by seq, truth frames by tick.

    A reply page holds at most ``reply_limit`` items *and* fits the reply message's size limit
    (``schemas.max_payload_bytes``): a 22-robot truth frame is ≈ 2.3 kB, so 5000 of them would
    not encode, and a page that does not encode is a reply never sent.  Truth frames are kept as
    the payloads the sim published, which also keeps a long match's log small.
    """

    _MARGIN_BYTES = 64 * 1024  # the page's own fields and msgpack headers

    def __init__(self, capacity: int, reply_limit: int) -> None:
        self.lock = threading.Lock()
        self.contacts: collections.deque[tuple[int, int, dict[str, Any]]] = collections.deque(
            maxlen=capacity
        )  # (seq, packed size, event)
        self.truth: collections.deque[tuple[int, bytes]] = collections.deque(maxlen=capacity)
        self.reply_limit = reply_limit

    def add(self, tick: int, truth: bytes, contacts: list[dict[str, Any]]) -> None:
        """Log tick ``tick``: its ``truth`` message as published (``schemas.encode("truth", …)``)
        and its contact events."""
        sized = [(int(c["seq"]), len(msgpack.packb(c, use_bin_type=True)), c) for c in contacts]
        with self.lock:
            self.truth.append((tick, truth))
            self.contacts.extend(sized)

    @staticmethod
    def _since(query: zenoh.Query) -> int:
        """The query's cursor; ``ValueError`` for one out of range (answered with an error)."""
        return keys.since_cursor(query.parameters.get("since"))

    def _page(self, kind: str, sizes: Iterable[int]) -> tuple[int, bool]:
        """How many of the items (in order, by packed size) go in one page; and whether more
        remain.  The first item always goes, whatever its size."""
        budget = schemas.max_payload_bytes(kind) - self._MARGIN_BYTES
        n, used = 0, 0
        for size in sizes:
            if n == self.reply_limit or (n > 0 and used + size > budget):
                return n, True
            n, used = n + 1, used + size
        return n, False

    def contacts_since(self, since: int) -> tuple[list[dict[str, Any]], bool]:
        with self.lock:
            items = [(size, c) for seq, size, c in self.contacts if seq > since]
        n, more = self._page("contacts_log", (size for size, _ in items))
        return [c for _, c in items[:n]], more

    def truth_since(self, since: int) -> tuple[list[dict[str, Any]], bool]:
        with self.lock:
            items = [packed for tick, packed in self.truth if tick > since]
        n, more = self._page("truth_log", (len(b) for b in items))
        frames = [msgpack.unpackb(b, raw=False) for b in items[:n]]
        for f in frames:
            del f["v"]  # a log frame is the truth message's body
        return frames, more


def _wait_tokens(
    session: zenoh.Session, wanted: list[str], timeout_s: float, stop: StopFlag
) -> list[str]:
    """Wait until a liveliness token exists for every key expression; return the missing ones."""
    deadline = time.monotonic() + timeout_s
    missing = list(wanted)
    while missing and time.monotonic() < deadline and not stop.is_set():
        still = []
        for k in missing:
            found = False
            for reply in session.liveliness().get(k, timeout=1.0):
                if reply.ok is not None:
                    found = True
            if not found:
                still.append(k)
        missing = still
        if missing:
            stop.wait(0.1)
    return missing


def main(config: SimServiceConfig, stop: StopFlag | None = None) -> int:
    """Serve ``config``'s match until its last tick (or ``stop``); 0, or 3 when a nav service
    never came up."""
    service = _SimService(config, stop or StopFlag())
    with open_session(config.zenoh, "sim") as session:
        fld = config.field
        others = alive_tokens(session, [f"soccer/{fld}/alive/sim/*"])
        if others:  # one field, one match
            print(f"sim: another simulator is running on {fld} ({', '.join(others)}); "
                  "not starting", file=sys.stderr, flush=True)  # fmt: skip
            return 3
        return service.serve(session)


# the wall-time split of the loop's phases (sim.loop.TickLoop.times_s) as sim_stats.json names it
_SPLIT_NAMES = {
    "read_s": "publish_s",
    "commands_s": "wait_commands_s",
    "observe_s": "record_s",
    "world_step_s": "world_step_s",
}


class _SimService:
    """One match: the world, the tick loop and its Zenoh ends (publisher, command source,
    queryables)."""

    def __init__(self, config: SimServiceConfig, stop: StopFlag) -> None:
        from sim.recorder import Recorder
        from sim.world import World

        sc = config.scenario
        self.config, self.stop, self.scenario = config, stop, sc
        self.mode = config.mode or sc.timing
        self.world = World(sc, seed=config.seed)
        self.first_obs = self.world.reset(seed=config.seed)
        self.info = scenario_info(sc, self.world, config)
        self.inbox = CommandInbox()
        self.logs = _Logs(config.log_capacity, config.log_reply_limit)
        self.drops = DropCounter()
        self.counters = SimCounters(sc.robot_ids)
        self.recorder = Recorder(sc, seed=config.seed, planner=config.planner)
        self.loop: TickLoop | None = None
        self.realtime: RealtimeSource | None = None  # the realtime command source, once running
        self.state_keys = {
            rid: zenoh.KeyExpr(keys.robot_key(config.field, rid, "robot_state"))
            for rid in sc.robot_ids
        }

    # ---------------------------------------------------------------------------- serving

    def serve(self, session: zenoh.Session) -> int:
        cfg, sc = self.config, self.scenario
        publisher = FieldPublisher(
            session,
            cfg.field,
            sc.robot_ids,
            logs=self.logs,
            counters=self.counters,
            clock_fields={"dt_s": sc.control_dt_s, "mode": self.mode, "match_id": cfg.match_id},
            poses_first=self.mode == "lockstep",
        )
        declared = self._declare(session)
        try:
            if not self._wait_for_nav(session, publisher):
                return 3
            publisher.refresh_heard()
            for r in sc.navigated:
                if r.goal is not None:
                    goal = {"x_m": r.goal[0], "y_m": r.goal[1]}
                    put_msg(publisher.robot[(r.id, "goal")], "goal", goal)
            print(f"sim ready: {sc.name}, {len(sc.robots)} robots, {self.mode}", flush=True)
            t_wall0, t_unix0, cpu0 = time.monotonic(), time.time(), time.process_time()
            self._run(publisher)
            result = self.recorder.finish()
            if cfg.out_dir is not None:
                window = {
                    "loop_start_unix_s": t_unix0,
                    "loop_end_unix_s": time.time(),
                    "loop_cpu_s": time.process_time() - cpu0,
                }
                self._write(result, publisher, time.monotonic() - t_wall0, window)
                if self.stop.is_set():  # stopped before the end: say so in the results
                    mark_interrupted(cfg.out_dir / "results.json")
            publisher.put_clock(
                self.world.tick, self.world.time_s, running=False, end_reason=self._end_reason()
            )
            self.stop.wait(cfg.linger_s)
        finally:
            publisher.close()
            for d in declared:
                d.undeclare()
        late = self.counters.totals("late_commands")
        if late:
            log.warning("sim: late commands: %s", late)
        return 0

    def _end_reason(self) -> str:
        """Why the match ended (the last clock says it): stopped, all_arrived or time_up."""
        if self.stop.is_set():
            return "stopped"
        navigated = {r.id for r in self.scenario.navigated}
        if navigated and self.loop is not None and navigated <= set(self.loop.arrived):
            return "all_arrived"
        return "time_up"

    def _run(self, publisher: FieldPublisher) -> None:
        """The tick loop with this service's command source and observers."""
        cfg, sc = self.config, self.scenario
        source: LockstepSource | RealtimeSource
        if self.mode == "lockstep":
            source = LockstepSource(
                self.inbox, self.counters, sc.control_dt_s, cfg.command_timeout_s
            )
        else:
            source = RealtimeSource(
                self.inbox,
                self.counters,
                sc.control_dt_s,
                watchdog_s=cfg.watchdog_s,
                realtime_factor=cfg.realtime_factor,
                stop=self.stop,
            )
        observers: list[Observer] = [publisher, RecorderObserver(self.recorder)]
        if cfg.progress:
            observers.append(ProgressObserver(n_ticks(sc), sc.name))
        self.loop = TickLoop(
            self.world,
            self.first_obs,
            source,
            observers,
            stop_when_done=cfg.stop_when_done,
            should_stop=self.stop.is_set,
        )
        if isinstance(source, RealtimeSource):
            self.realtime = source
            source.start()
        self.loop.run()

    def _write(
        self,
        result: Any,
        publisher: FieldPublisher,
        loop_wall_s: float,
        window: dict[str, float],
    ) -> None:
        """``out_dir/results.json`` (and the trajectory) and ``out_dir/sim_stats.json``;
        ``window``: the loop's start and end (Unix time) and this process's CPU seconds over it
        (benchmarks read other processes' CPU over the same window)."""
        from sim.runner import write_results

        out_dir = self.config.out_dir
        assert out_dir is not None and self.loop is not None
        write_results(result, out_dir)
        world = self.world
        stats = {
            "match_id": self.config.match_id,
            "mode": self.mode,
            "ticks": world.tick,
            "last_truth_tick": publisher.last_truth_tick,
            "last_contact_seq": publisher.last_contact_seq,
            "sim_time_s": world.time_s,
            "loop_wall_s": loop_wall_s,
            "real_time_factor": world.time_s / loop_wall_s if loop_wall_s > 0 else None,
            **window,
            "loop_time_split_s": {_SPLIT_NAMES[k]: v for k, v in self.loop.times_s.items()},
            "dropped": self.drops.snapshot(),
            "late_commands": self.counters.totals("late_commands"),
            "watchdog_stops": self.counters.totals("watchdog_stops"),
            "realtime_tick_late_s": self.realtime.tick_lateness() if self.realtime else None,
        }
        (out_dir / "sim_stats.json").write_text(json.dumps(stats, indent=2))

    def _wait_for_nav(self, session: zenoh.Session, publisher: FieldPublisher) -> bool:
        """Wait for every navigated robot's nav token (and ``wait_for``'s), then for the navs'
        subscriptions to reach the sensor publishers; False (logged) on a timeout."""
        cfg, fld = self.config, self.config.field
        navigated = [r.id for r in self.scenario.navigated]
        wait_keys = [keys.alive_key(fld, "nav", rid) for rid in navigated]
        wait_keys += [f"soccer/{fld}/alive/{w}" for w in cfg.wait_for]
        t_wait = time.monotonic()
        missing = _wait_tokens(session, wait_keys, cfg.wait_for_nav_s, self.stop)
        if missing:
            log.error("sim: gave up waiting for %s", ", ".join(missing))
            waited = time.monotonic() - t_wait
            print(f"sim: missing after {waited:.0f} s: {', '.join(missing)}", flush=True)
            return False
        # liveliness says a nav is up; matching says its subscriptions have reached us
        sensor_pubs = [publisher.robot[(rid, kind)] for rid in navigated for kind in ("ir", "pose")]
        unmatched = wait_matching(sensor_pubs, cfg.wait_for_nav_s, self.stop)
        if unmatched:
            log.error("sim: no subscriber for %s", ", ".join(unmatched))
            return False
        return True

    # ------------------------------------------------------------------------ the queryables

    def _declare(self, session: zenoh.Session) -> list[Any]:
        """The wheels subscriber, the queryables and the liveliness token (undeclare in order:
        the token first)."""
        fld = self.config.field
        sub = declare_decoded_subscriber(
            session,
            keys.robot_pattern(fld, "wheels"),
            "wheels",
            self.inbox.on_wheels,
            self.drops,
            name="sim",
        )
        queryables = [
            session.declare_queryable(keys.field_key(fld, "scenario"), self._answer_scenario),
            session.declare_queryable(keys.robot_pattern(fld, "robot_state"), self._answer_state),
            session.declare_queryable(
                keys.field_key(fld, "contacts_log"), self._answer_log_contacts
            ),
            session.declare_queryable(keys.field_key(fld, "truth_log"), self._answer_log_truth),
        ]
        token = session.liveliness().declare_token(keys.alive_key(fld, "sim", self.config.match_id))
        return [token, *queryables, sub]

    def _answer_scenario(self, q: zenoh.Query) -> None:
        reply_msg(q, "scenario", self.info, keys.field_key(self.config.field, "scenario"))

    def _answer_state(self, q: zenoh.Query) -> None:
        """One reply per robot the query names (``robot/b1/state``, ``robot/*/state``,
        ``soccer/**``), each on the robot's own key."""
        for rid, key in self.state_keys.items():
            if not key.intersects(q.key_expr):
                continue
            arrived = self.loop is not None and rid in self.loop.arrived
            body = self.counters.state_reply(rid, arrived)
            if body is not None:
                reply_msg(q, "state", {**body, "dropped": self.drops.snapshot()}, str(key))

    def _cursor(self, q: zenoh.Query) -> int | None:
        """The query's ``since``; None (and an error reply) when it is out of range."""
        try:
            return self.logs._since(q)
        except ValueError as exc:
            q.reply_err(str(exc).encode())
            return None

    def _answer_log_contacts(self, q: zenoh.Query) -> None:
        if (since := self._cursor(q)) is None:
            return
        items, more = self.logs.contacts_since(since)
        key = keys.field_key(self.config.field, "contacts_log")
        reply_msg(q, "contacts_log", {"events": items, "more": more}, key)

    def _answer_log_truth(self, q: zenoh.Query) -> None:
        if (since := self._cursor(q)) is None:
            return
        items, more = self.logs.truth_since(since)
        key = keys.field_key(self.config.field, "truth_log")
        reply_msg(q, "truth_log", {"frames": items, "more": more}, key)


def mark_interrupted(results_json: Path) -> None:
    """Add ``"interrupted": true`` to a results.json (a run that did not reach its end)."""
    data = json.loads(results_json.read_text())
    data["interrupted"] = True
    results_json.write_text(json.dumps(data, indent=2))
