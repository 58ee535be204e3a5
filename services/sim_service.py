"""The field simulator as a Zenoh service.

Hosts a :class:`sim.world.World`; every control tick it publishes each robot's ``imu``, ``gps``
(when a fix is due), ``ir`` and ``pose`` (pose last — it is what triggers navigation), the field's
``clock``, ``truth`` and ``contacts``, and applies the ``cmd/wheels`` it receives.

Timing (docs/architecture.md):

- lockstep: after publishing tick k it waits (bounded) for tick k's command of every navigated
  robot still under way; a late robot is counted and its last command held.  Same scenario and
  seed → the same results as the in-process runner.
- realtime: wall-clock ticks; a robot whose latest command is older than ``watchdog_s`` is
  stopped.

Queryables: ``scenario``, ``robot/{id}/state`` (source "sim"), ``log/contacts?since=SEQ`` and
``log/truth?since=TICK`` (bounded logs for catch-up).  Liveliness: ``alive/sim/{match_id}``.
"""

from __future__ import annotations

import collections
import dataclasses
import json
import logging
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
from services.transport import (
    DropCounter,
    ZenohEndpoints,
    declare_decoded_subscriber,
    declare_msgpack_publisher,
    make_config,
    put_msg,
    reply_msg,
)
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


class _Commands:
    """Latest wheel command per robot, with the tick it answers and when it arrived."""

    def __init__(self) -> None:
        self.cond = threading.Condition()
        self.latest: dict[str, tuple[int, tuple[float, float, float], float]] = {}
        self.cv_self: dict[tuple[str, int], float] = {}

    def on_wheels(self, key: str, msg: dict[str, Any]) -> None:
        rid = key.split("/")[3]
        w = msg["wheel_speeds_radps"]
        cv = msg.get("cv_self")
        with self.cond:
            if cv is not None:
                self.cv_self[(rid, int(msg["tick"]))] = float(cv)
            self.latest[rid] = (
                int(msg["tick"]),
                (float(w[0]), float(w[1]), float(w[2])),
                time.monotonic(),
            )
            self.cond.notify_all()

    def wait_tick(self, robots: Iterable[str], tick: int, timeout_s: float) -> set[str]:
        """Wait until every robot has answered ``tick``; return the late ones."""
        want = set(robots)
        deadline = time.monotonic() + timeout_s
        with self.cond:
            while True:
                late = {r for r in want if self.latest.get(r, (-1,))[0] < tick}
                remaining = deadline - time.monotonic()
                if not late or remaining <= 0:
                    return late
                self.cond.wait(remaining)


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
        raw = query.parameters.get("since")
        try:
            return int(raw) if raw is not None else -1
        except ValueError:
            return -1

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
    session: zenoh.Session, keys: list[str], timeout_s: float, stop: StopFlag
) -> list[str]:
    """Wait until a liveliness token exists for every key expression; return the missing ones."""
    deadline = time.monotonic() + timeout_s
    missing = list(keys)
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


def _wait_matching(pubs: list[zenoh.Publisher], timeout_s: float, stop: StopFlag) -> list[str]:
    """Wait until every publisher has a matching subscriber; return the keys still unmatched."""
    deadline = time.monotonic() + timeout_s
    missing = pubs
    while missing and time.monotonic() < deadline and not stop.is_set():
        missing = [p for p in missing if not p.matching_status.matching]
        if missing:
            stop.wait(0.02)
    return [str(p.key_expr) for p in missing]


def main(config: SimServiceConfig, stop: StopFlag | None = None) -> int:
    from sim.recorder import Recorder, has_arrived
    from sim.runner import write_results
    from sim.world import World

    stop = stop or StopFlag()
    sc = config.scenario
    mode = config.mode or sc.timing
    fld = config.field
    world = World(sc, seed=config.seed)
    obs = world.reset(seed=config.seed)
    info = scenario_info(sc, world, config)
    navigated = [r.id for r in sc.navigated]
    goals = {r.id: r.goal for r in sc.navigated}
    commands = _Commands()
    logs = _Logs(config.log_capacity, config.log_reply_limit)
    drops = DropCounter()
    recorder = Recorder(sc, seed=config.seed, planner=config.planner)
    late_counts: collections.Counter[str] = collections.Counter()
    arrived: set[str] = set()
    watchdog_stopped: set[str] = set()
    watchdog_count: collections.Counter[str] = collections.Counter()
    applied: dict[str, tuple[tuple[float, float, float], float | None]] = {}
    stopped_after: dict[str, float] = {}  # age of the last command when the watchdog stopped
    max_applied_age: collections.Counter[str] = collections.Counter()
    n_ticks = round(sc.duration_s / sc.control_dt_s)

    with zenoh.open(make_config(config.zenoh)) as session:

        def pub(key: str) -> zenoh.Publisher:
            return declare_msgpack_publisher(session, key)

        pubs = {
            (rid, s): pub(keys.robot_key(fld, rid, s))
            for rid in sc.robot_ids
            for s in ("ir", "gps", "imu", "pose", "goal")
        }
        clock_pub, truth_pub, contacts_pub = (
            pub(keys.field_key(fld, n)) for n in ("clock", "truth", "contacts")
        )
        subs = [
            declare_decoded_subscriber(
                session,
                keys.robot_pattern(fld, "wheels"),
                "wheels",
                commands.on_wheels,
                drops,
                name="sim",
            ),
        ]

        def answer_scenario(q: zenoh.Query) -> None:
            reply_msg(q, "scenario", info, keys.field_key(fld, "scenario"))

        state_keys = {
            rid: zenoh.KeyExpr(keys.robot_key(fld, rid, "robot_state")) for rid in sc.robot_ids
        }

        def answer_state(q: zenoh.Query) -> None:
            """One reply per robot the query names (``robot/b1/state``, ``robot/*/state``,
            ``soccer/**``), each on the robot's own key."""
            for rid, key in state_keys.items():
                if key.intersects(q.key_expr):
                    answer_robot_state(q, rid, str(key))

        def answer_robot_state(q: zenoh.Query, rid: str, key: str) -> None:
            with state_lock:
                tr = last_truth.get(rid)
                cmd, age = applied.get(rid, ((0.0, 0.0, 0.0), None))
            if tr is None:
                return
            reply_msg(
                q,
                "state",
                {
                    "source": "sim",
                    "robot": rid,
                    "truth": tr,
                    "arrived": rid in arrived,
                    "late_commands": late_counts.get(rid, 0),
                    "wheels_applied_radps": list(cmd),
                    "command_age_s": age,
                    "watchdog_stopped": rid in watchdog_stopped,
                    "watchdog_stops": watchdog_count.get(rid, 0),
                    "watchdog_stopped_after_s": stopped_after.get(rid),
                    "max_applied_command_age_s": max_applied_age.get(rid, 0.0),
                },
                key,
            )

        def answer_log_contacts(q: zenoh.Query) -> None:
            items, more = logs.contacts_since(logs._since(q))
            reply_msg(
                q,
                "contacts_log",
                {"events": items, "more": more},
                keys.field_key(fld, "contacts_log"),
            )

        def answer_log_truth(q: zenoh.Query) -> None:
            items, more = logs.truth_since(logs._since(q))
            reply_msg(
                q, "truth_log", {"frames": items, "more": more}, keys.field_key(fld, "truth_log")
            )

        state_lock = threading.Lock()
        last_truth: dict[str, dict[str, Any]] = {}
        queryables = [
            session.declare_queryable(keys.field_key(fld, "scenario"), answer_scenario),
            session.declare_queryable(keys.robot_pattern(fld, "robot_state"), answer_state),
            session.declare_queryable(keys.field_key(fld, "contacts_log"), answer_log_contacts),
            session.declare_queryable(keys.field_key(fld, "truth_log"), answer_log_truth),
        ]
        token = session.liveliness().declare_token(keys.alive_key(fld, "sim", config.match_id))
        try:
            wait_keys = [keys.alive_key(fld, "nav", rid) for rid in navigated]
            wait_keys += [f"soccer/{config.field}/alive/{w}" for w in config.wait_for]
            missing = _wait_tokens(session, wait_keys, config.wait_for_nav_s, stop)
            if missing:
                log.error("sim: gave up waiting for %s", ", ".join(missing))
                print(
                    f"sim: missing after {config.wait_for_nav_s:.0f} s: {', '.join(missing)}",
                    flush=True,
                )
                return 3
            # liveliness says a nav is up; matching says its subscriptions have reached us
            sensor_pubs = [pubs[(rid, kind)] for rid in navigated for kind in ("ir", "pose")]
            unmatched = _wait_matching(sensor_pubs, config.wait_for_nav_s, stop)
            if unmatched:
                log.error("sim: no subscriber for %s", ", ".join(unmatched))
                return 3
            for rid, g in goals.items():
                if g is not None:
                    put_msg(pubs[(rid, "goal")], "goal", {"x_m": g[0], "y_m": g[1]})
            print(f"sim ready: {sc.name}, {len(sc.robots)} robots, {mode}", flush=True)
            bar = _progress(config.progress, n_ticks, sc.name)
            t_wall0 = time.monotonic()
            timers = collections.Counter[str]()
            last_tick_published, last_seq_published = -1, -1
            for _ in range(n_ticks):
                if stop.is_set():
                    break
                t_a = time.perf_counter()
                tick, t = world.tick, world.time_s
                truth = world.truth()
                truth_msg = {
                    "tick": tick,
                    "time_s": t,
                    "robots": [dict(id=rid, **_truth_fields(tr)) for rid, tr in truth.items()],
                }
                contacts = [c.to_dict() for c in world.drain_contacts()]
                with state_lock:
                    last_truth.update({r["id"]: r for r in truth_msg["robots"]})
                truth_payload = schemas.encode("truth", truth_msg)  # logged, and published
                logs.add(tick, truth_payload, contacts)
                last_tick_published = tick
                if contacts:
                    last_seq_published = int(contacts[-1]["seq"])
                put_msg(
                    clock_pub,
                    "clock",
                    {
                        "tick": tick,
                        "time_s": t,
                        "dt_s": sc.control_dt_s,
                        "mode": mode,
                        "match_id": config.match_id,
                        "running": True,
                    },
                )
                for rid, o in obs.items():
                    # encode only what someone listens to (raw gps/imu are for localize and
                    # tools; movers' sensors often go unheard)
                    listened = {
                        kind
                        for kind in ("imu", "gps", "ir", "pose")
                        if pubs[(rid, kind)].matching_status.matching
                    }
                    if "imu" in listened:
                        put_msg(
                            pubs[(rid, "imu")],
                            "imu",
                            {
                                "tick": tick,
                                "time_s": t,
                                "yaw_rad": o.imu.yaw_rad,
                                "yaw_rate_radps": o.imu.yaw_rate_radps,
                            },
                        )
                    if o.gps is not None and "gps" in listened:
                        put_msg(
                            pubs[(rid, "gps")],
                            "gps",
                            {
                                "tick": tick,
                                "time_s": t,
                                "x_m": o.gps.x_m,
                                "y_m": o.gps.y_m,
                                "sigma_m": o.gps.sigma_m,
                            },
                        )
                    if "ir" in listened:
                        put_msg(
                            pubs[(rid, "ir")],
                            "ir",
                            {"tick": tick, "time_s": t, "ranges_m": o.ir_ranges_m.tolist()},
                        )
                    p = o.pose
                    if "pose" in listened:
                        put_msg(
                            pubs[(rid, "pose")],
                            "pose",
                            {
                                "tick": tick,
                                "time_s": t,
                                "x_m": p.x_m,
                                "y_m": p.y_m,
                                "yaw_rad": p.yaw_rad,
                                "vx_mps": p.vx_mps,
                                "vy_mps": p.vy_mps,
                                "cov": [float(v) for v in p.cov.reshape(-1)],
                            },
                        )
                truth_pub.put(truth_payload)
                t_b = time.perf_counter()
                timers["publish_s"] += t_b - t_a
                if contacts:
                    put_msg(
                        contacts_pub, "contacts", {"tick": tick, "time_s": t, "events": contacts}
                    )

                for rid in navigated:
                    if rid not in arrived:
                        tr = truth[rid]
                        if has_arrived(tr.x_m, tr.y_m, goals[rid], sc.arrival_tolerance_m):
                            arrived.add(rid)
                active = [r for r in navigated if r not in arrived]
                if mode == "lockstep":
                    late = commands.wait_tick(active, tick, config.command_timeout_s)
                    for r in late:
                        late_counts[r] += 1
                    if late:
                        log.warning(
                            "sim: tick %d: late commands from %s (held)",
                            tick,
                            ", ".join(sorted(late)),
                        )
                else:
                    target = t_wall0 + (t + sc.control_dt_s) / config.realtime_factor
                    stop.wait(max(0.0, target - time.monotonic()))
                now = time.monotonic()
                t_c = time.perf_counter()
                timers["wait_commands_s"] += t_c - t_b
                wheel_cmds: dict[str, tuple[float, float, float]] = {}
                cvs: dict[str, float] = {}
                with commands.cond:
                    for rid in navigated:
                        if rid in arrived:
                            wheel_cmds[rid] = (0.0, 0.0, 0.0)
                            continue
                        entry = commands.latest.get(rid)
                        # realtime watchdog: a command that will be older than watchdog_s before
                        # the next tick is not applied, so no robot runs on a command older
                        # than watchdog_s
                        stale = entry is None or (
                            mode == "realtime"
                            and now - entry[2] + sc.control_dt_s > config.watchdog_s
                        )
                        wheel_cmds[rid] = (0.0, 0.0, 0.0) if stale else entry[1]  # type: ignore[index]
                        if stale and entry is not None and rid not in watchdog_stopped:
                            watchdog_stopped.add(rid)
                            watchdog_count[rid] += 1
                            stopped_after[rid] = now - entry[2]
                            log.warning(
                                "sim: watchdog stopped %s (command %.3f s old)", rid, now - entry[2]
                            )
                        elif not stale and entry is not None:
                            watchdog_stopped.discard(rid)
                            max_applied_age[rid] = max(max_applied_age[rid], now - entry[2])
                        with state_lock:
                            applied[rid] = (
                                wheel_cmds[rid],
                                (now - entry[2]) if entry is not None else None,
                            )
                        cv = commands.cv_self.pop((rid, tick), None)
                        if cv is not None:
                            cvs[rid] = cv
                recorder.record(tick, t, truth, contacts, cvs, wheel_cmds)
                if bar is not None:
                    bar.update(1)
                if config.stop_when_done and navigated and len(arrived) == len(navigated):
                    break
                t_d = time.perf_counter()
                obs = world.step(wheel_cmds)
                timers["world_step_s"] += time.perf_counter() - t_d
                timers["record_s"] += t_d - t_c
            if bar is not None:
                bar.close()
            result = recorder.finish()
            if config.out_dir is not None:
                write_results(result, config.out_dir)
                loop_wall_s = time.monotonic() - t_wall0
                stats = {
                    "match_id": config.match_id,
                    "mode": mode,
                    "ticks": world.tick,
                    "last_truth_tick": last_tick_published,
                    "last_contact_seq": last_seq_published,
                    "sim_time_s": world.time_s,
                    "loop_wall_s": loop_wall_s,
                    "real_time_factor": world.time_s / loop_wall_s if loop_wall_s > 0 else None,
                    "loop_time_split_s": dict(timers),
                    "dropped": drops.snapshot(),
                    "late_commands": dict(late_counts),
                    "watchdog_stops": dict(watchdog_count),
                }
                (config.out_dir / "sim_stats.json").write_text(json.dumps(stats, indent=2))
            put_msg(
                clock_pub,
                "clock",
                {
                    "tick": world.tick,
                    "time_s": world.time_s,
                    "dt_s": sc.control_dt_s,
                    "mode": mode,
                    "match_id": config.match_id,
                    "running": False,
                },
            )
            stop.wait(config.linger_s)
        finally:
            token.undeclare()
            for q in queryables:
                q.undeclare()
            for s in subs:
                s.undeclare()
    if late_counts:
        log.warning("sim: late commands: %s", dict(late_counts))
    return 0


def _truth_fields(tr: Any) -> dict[str, float]:
    return {
        "x_m": float(tr.x_m),
        "y_m": float(tr.y_m),
        "yaw_rad": float(tr.yaw_rad),
        "vx_mps": float(tr.vx_mps),
        "vy_mps": float(tr.vy_mps),
        "omega_radps": float(tr.omega_radps),
    }


def _progress(enabled: bool, total: int, name: str) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=name, unit="tick", leave=False)
