"""Peers over real Zenoh: the peer table, its staleness and lockstep wait, and Zenoh = in-process.

The lockstep comparison uses a planner that takes peers and records them (the planner's own use
of peers is tested in tests/pfoa): a nav over Zenoh and the in-process runner must hand every
robot the same peers, float for float, at every tick.
"""

from __future__ import annotations

import dataclasses
import json
import math
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import zenoh

import schemas
from pfoa import Command, Peer, PeerParams, PlannerProtocol, RobotParams, make_planner
from pfoa.peers import peers_from_estimates
from schemas import keys
from services.clock_feed import ClockFeed
from services.lifecycle import StopFlag
from services.nav import NavInstance
from services.peers import PeerFeed
from services.sim_service import SimServiceConfig
from services.sim_service import main as sim_main
from services.transport import ZenohEndpoints
from sim.runner import run_inproc, write_results
from sim.scenario import MoverSpec, RobotSpec, Scenario
from sim.scenarios import load_scenario
from tests.services.helpers import wait_until

_ENC = zenoh.Encoding("application/msgpack")
_COV = [0.0025, 0.0, 0.0, 0.0, 0.0025, 0.0, 0.0, 0.0, 0.0001]


def _pose(tick: int, t: float, x: float, cov: Sequence[float] = _COV) -> dict[str, Any]:
    return {
        "tick": tick,
        "time_s": t,
        "x_m": x,
        "y_m": 1.0,
        "yaw_rad": 0.0,
        "vx_mps": 0.5,
        "vy_mps": 0.0,
        "cov": list(cov),
    }


def _put(session: zenoh.Session, rid: str, msg: dict[str, Any]) -> None:
    session.put(keys.robot_key("field0", rid, "pose"), schemas.encode("pose", msg), encoding=_ENC)


def test_feed_keeps_peers_drops_stale_uncertain_and_scripted(
    client_session: zenoh.Session,
) -> None:
    feed = PeerFeed(
        client_session,
        "field0",
        radius_m=0.2,
        params=PeerParams(max_age_s=0.5, max_position_sigma_m=0.25),
        scripted=["m1"],
        expected=["b1", "b2", "b3"],
        wait_s=0.3,
    )
    try:
        time.sleep(0.3)  # the subscription reaches the router
        _put(client_session, "b1", _pose(4, 2.0, 0.0))
        _put(client_session, "b2", _pose(4, 2.0, 3.0))
        _put(client_session, "m1", _pose(4, 2.0, 5.0))  # a scripted mover: IR only
        vague = [0.09, 0.0, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.0]  # σ = 0.3 m
        _put(client_session, "b3", _pose(4, 2.0, 6.0, vague))
        assert wait_until(lambda: len(feed.snapshot()) == 3, 5.0), feed.snapshot()
        assert "m1" not in feed.snapshot()
        # b1 at t = 2.2: b2's pose is 0.2 s old; b3 is too uncertain
        assert feed.peers_for("b1", 2.2) == (Peer(3.0, 1.0, 0.5, 0.0, 0.2, 2.2 - 2.0, "b2"),)
        assert [p.id for p in feed.peers_for("b2", 2.0)] == ["b1"]
        assert feed.peers_for("b1", 2.6) == ()  # 0.6 s > max_age_s: IR only
        # lockstep: tick 4 is complete for everyone expected; tick 5 is not — until wait_s
        assert feed.ready("b1", 4)
        assert not feed.ready("b1", 5)
        time.sleep(0.35)
        assert feed.ready("b1", 5)
        assert feed.drops.snapshot().get("peers: late") == 1
    finally:
        feed.close()


def test_feed_wakes_listeners_only_when_readiness_can_change_and_shares_the_peers(
    client_session: zenoh.Session,
) -> None:
    """A pose wakes the listeners only when the lowest or second-lowest expected tick moved;
    ``peers_for`` equals :func:`peers_from_estimates` for every robot, before and after the
    table changes (the shared build is rebuilt)."""
    params = PeerParams(max_age_s=0.5, max_position_sigma_m=0.25)
    feed = PeerFeed(
        client_session, "field0", radius_m=0.2, params=params, expected=["b1", "b2", "b3"]
    )
    calls: list[int] = []  # the calls a pose made (not the waiting robots' periodic ones)
    feed.add_listener(
        lambda: calls.append(1) if threading.current_thread().name != "peers-wait" else None
    )
    try:
        time.sleep(0.3)  # the subscription reaches the router

        def put_and_wait(rid: str, tick: int, x: float, n_robots: int) -> None:
            _put(client_session, rid, _pose(tick, 0.02 * tick, x))
            assert wait_until(
                lambda: (
                    feed.snapshot().get(rid, {}).get("tick") == tick
                    and len(feed.snapshot()) == n_robots
                ),
                5.0,
            ), feed.snapshot()

        put_and_wait("b1", 1, 0.0, 1)  # ticks (1, -1, -1): the lowest two stay (-1, -1)
        assert calls == []
        put_and_wait("b2", 1, 1.0, 2)  # (1, 1, -1): (-1, 1)
        assert len(calls) == 1
        put_and_wait("x9", 1, 2.0, 3)  # not expected (a robot nobody waits for): no call
        assert len(calls) == 1
        put_and_wait("b3", 1, 3.0, 4)  # (1, 1, 1)
        assert len(calls) == 2

        def by_hand(rid: str, now_s: float) -> tuple[Peer, ...]:
            with feed._lock:
                est = {k: e.estimate for k, e in feed._table.items()}
            return peers_from_estimates(rid, est, now_s, 0.2, params)

        for rid in ("b1", "b2", "b3", "x9"):
            assert feed.peers_for(rid, 0.05) == by_hand(rid, 0.05), rid
            assert [p.id for p in feed.peers_for(rid, 0.05)] == sorted(
                {"b1", "b2", "b3", "x9"} - {rid}
            )
        assert feed.ready("b1", 1)
        put_and_wait("b2", 2, 1.5, 4)  # (1, 2, 1): the lowest two stay (1, 1)
        assert len(calls) == 2
        assert not feed.ready("b1", 2)  # b3 has not come
        assert feed.peers_for("b1", 0.05) == by_hand("b1", 0.05)  # b2 moved: rebuilt
        assert next(p.x_m for p in feed.peers_for("b1", 0.05) if p.id == "b2") == 1.5
        put_and_wait("b3", 2, 3.5, 4)  # (1, 2, 2): (1, 2) — b1 may plan tick 2 now
        assert len(calls) == 3
        assert feed.ready("b1", 2)
        assert not feed.ready("b2", 2)  # b1 itself is still behind for the others
        assert "peers: late" not in feed.drops.snapshot()
    finally:
        feed.close()


def test_feed_hands_a_hosted_robot_its_own_poses_and_counts_its_drops(
    client_session: zenoh.Session,
) -> None:
    """A robot of the process gets its own poses from the table (once each), its malformed
    poses and its handler's failures count in its own counter, another robot's in the
    table's, and a failing handler still lets the pose wake the listeners."""
    from services.transport import DropCounter

    feed = PeerFeed(client_session, "field0", radius_m=0.2, expected=["b1", "b2"])
    own: list[tuple[str, int]] = []
    b1_drops = DropCounter()
    woken: list[int] = []

    def on_b1(key: str, msg: dict[str, Any]) -> None:
        own.append((key, msg["tick"]))
        if msg["tick"] == 3:
            raise RuntimeError("the handler fails on tick 3")

    feed.add_own("b1", on_b1, b1_drops)
    feed.add_listener(
        lambda: woken.append(1) if threading.current_thread().name != "peers-wait" else None
    )
    b1_key = keys.robot_key("field0", "b1", "pose")
    try:
        time.sleep(0.3)  # the subscription reaches the router
        _put(client_session, "b2", _pose(1, 0.02, 1.0))
        _put(client_session, "b1", _pose(1, 0.02, 0.0))
        assert wait_until(lambda: own == [(b1_key, 1)], 5.0), own
        assert [p.id for p in feed.peers_for("b2", 0.02)] == ["b1"]  # and it is a peer
        bad = b"\xc1 not msgpack"
        for rid in ("b1", "b2"):
            client_session.put(keys.robot_key("field0", rid, "pose"), bad, encoding=_ENC)
        assert wait_until(lambda: b1_drops.total == 1 and feed.drops.total == 1, 5.0)
        assert list(b1_drops.snapshot()) == ["pose: <payload>: malformed"]
        _put(client_session, "b2", _pose(3, 0.06, 1.0))
        n_woken = len(woken)
        _put(client_session, "b1", _pose(3, 0.06, 0.0))  # the handler raises
        assert wait_until(lambda: b1_drops.snapshot().get("pose: handler error") == 1, 5.0)
        assert wait_until(lambda: len(woken) > n_woken, 5.0)  # the lowest ticks moved to 3
        assert feed.snapshot()["b1"]["tick"] == 3
        feed.remove_own("b1")
        _put(client_session, "b1", _pose(4, 0.08, 0.0))
        assert wait_until(lambda: feed.snapshot()["b1"]["tick"] == 4, 5.0)
        assert own == [(b1_key, 1), (b1_key, 3)]
        assert feed.drops.total == 1
    finally:
        feed.close()


def test_a_failing_listener_counts_in_its_own_drops_and_the_others_are_still_woken(
    client_session: zenoh.Session,
) -> None:
    """A pose wakes every listener even when one raises (one hosted robot's failed step must
    not keep the others from planning); the failure counts as ``peers: handler error`` in the
    failing listener's counter, not in the counter of the robot whose pose it was."""
    from services.transport import DropCounter

    feed = PeerFeed(client_session, "field0", radius_m=0.2, expected=["b1", "b2"])
    b1_drops, failing_drops = DropCounter(), DropCounter()
    woken: list[int] = []

    def failing() -> None:
        raise RuntimeError("this robot's step fails")

    feed.add_own("b1", lambda key, msg: None, b1_drops)
    feed.add_listener(failing, failing_drops)  # first: called before the other
    feed.add_listener(lambda: woken.append(1))
    try:
        time.sleep(0.3)  # the subscription reaches the router
        _put(client_session, "b2", _pose(1, 0.02, 1.0))
        assert wait_until(lambda: failing_drops.total == 1, 5.0)
        assert wait_until(lambda: len(woken) == 1, 5.0)
        _put(client_session, "b1", _pose(1, 0.02, 0.0))  # b1's pose moves the lowest ticks
        assert wait_until(lambda: len(woken) == 2, 5.0)
        assert failing_drops.snapshot() == {"peers: handler error": 2}
        assert b1_drops.total == 0 and feed.drops.total == 0
        feed.remove_listener(failing)
        _put(client_session, "b1", _pose(2, 0.04, 0.0))
        _put(client_session, "b2", _pose(2, 0.04, 1.0))
        assert wait_until(lambda: len(woken) >= 3, 5.0)
        assert failing_drops.total == 2
    finally:
        feed.close()


class _Recording:
    """PFOA with a peer log: takes peers (``peer_params``), records them, plans without them."""

    def __init__(self, inner: PlannerProtocol, log: list[Any]) -> None:
        self.inner = inner
        self.log = log
        self.peer_params = PeerParams()

    @property
    def robot(self) -> RobotParams:
        return self.inner.robot

    def step(
        self,
        ranges_m: Sequence[float],
        pose: Sequence[float],
        goal: Sequence[float],
        dt: float,
        peers: Sequence[Peer] = (),
    ) -> Command:
        self.log.append((tuple(float(v) for v in pose), tuple(peers)))
        return self.inner.step(ranges_m, pose, goal, dt)

    def reset(self) -> None:
        self.inner.reset()


def _scenario() -> Scenario:
    """soccer-swap-6 for 3 s, with one scripted mover that must not become a peer."""
    sc = load_scenario("soccer-swap-6")
    bounce = MoverSpec(kind="bounce", speed_mps=0.3, heading_rad=0.5)
    mover = RobotSpec(id="m1", start=(0.0, 3.5, 0.0), planner=None, mover=bounce)
    return dataclasses.replace(sc, duration_s=3.0, robots=(*sc.robots, mover))


def test_lockstep_over_zenoh_hands_the_inproc_peers(
    router_endpoint: str, client_session: zenoh.Session, tmp_path: Path
) -> None:
    sc = _scenario()
    nav_ids = [r.id for r in sc.navigated]
    logs_in: dict[str, list[Any]] = {rid: [] for rid in nav_ids}
    logs_z: dict[str, list[Any]] = {rid: [] for rid in nav_ids}

    def factory(name: str, spec: RobotSpec, scenario: Scenario, world_map: Any) -> Any:
        inner = make_planner(name, robot=scenario.robot, world_map=world_map)
        return _Recording(inner, logs_in[spec.id])

    write_results(run_inproc(sc, seed=3, planner_factory=factory), tmp_path / "inproc")

    feed = PeerFeed(
        client_session, "field0", radius_m=sc.robot.radius_m, scripted=["m1"], expected=nav_ids
    )
    clock = ClockFeed(client_session, "field0")  # one clock subscription, as in a nav process
    navs = [
        NavInstance(
            client_session,
            "field0",
            r.id,
            _Recording(make_planner("pfoa", robot=sc.robot), logs_z[r.id]),  # type: ignore[arg-type]
            "pfoa",
            goal=r.goal,
            lockstep=True,
            peer_feed=feed,
            clock_feed=clock,
        )
        for r in sc.navigated
    ]
    # the order the sim's sensors arrive in, through one subscriber (one thread: as received)
    arrivals: list[tuple[int, str, str]] = []

    def on_sensor(sample: zenoh.Sample) -> None:
        parts = str(sample.key_expr).split("/")
        kind = parts[-1]
        if kind in ("ir", "pose"):
            tick = schemas.decode(kind, sample.payload.to_bytes())["tick"]
            arrivals.append((tick, kind, parts[3]))

    order_sub = client_session.declare_subscriber("soccer/field0/robot/*/*", on_sensor)
    stop = StopFlag(install_signals=False)
    cfg = SimServiceConfig(
        scenario=sc,
        seed=3,
        zenoh=ZenohEndpoints(mode="peer", connect=(router_endpoint,)),
        command_timeout_s=10.0,
        wait_for_nav_s=20.0,
        out_dir=tmp_path / "zenoh",
        linger_s=0.0,
    )
    rc: list[int] = []
    sim = threading.Thread(target=lambda: rc.append(sim_main(cfg, stop)), daemon=True)
    sim.start()
    try:
        sim.join(120.0)
        assert not sim.is_alive() and rc == [0]
    finally:
        stop.event.set()
        sim.join(10.0)
        for n in navs:
            n.close()
        feed.close()
        clock.close()
        order_sub.undeclare()
    assert "peers: late" not in feed.drops.snapshot()
    assert all(n.drops.total == 0 for n in navs), [n.drops.snapshot() for n in navs]
    # lockstep: every robot's pose of a tick before any robot's IR of it (services.sim_publish)
    ticks = sorted({k for k, _, _ in arrivals})
    assert len(ticks) > 10
    for k in ticks:
        seq = [kind for tick, kind, _ in arrivals if tick == k]
        n_pose = len(sc.robots)  # the mover's pose too (the feed, not the sim, leaves it out)
        assert seq[:n_pose] == ["pose"] * n_pose and set(seq[n_pose:]) == {"ir"}, (k, seq)
    for rid in nav_ids:
        assert logs_in[rid], rid
        # five peers per step (the mover is not one), at age 0 in lockstep
        assert all(len(peers) == 5 and peers[0].age_s == 0.0 for _, peers in logs_in[rid])
        assert all(rid not in {p.id for p in peers} for _, peers in logs_in[rid])
        n = len(logs_in[rid])
        assert logs_z[rid][:n] == logs_in[rid], rid
    a = json.loads((tmp_path / "inproc" / "results.json").read_text())
    b = json.loads((tmp_path / "zenoh" / "results.json").read_text())
    assert a == b
    assert math.isfinite(a["end_time_s"])


def test_a_late_peer_counts_in_the_waiting_navs_published_drops(
    client_session: zenoh.Session,
) -> None:
    """A peer's pose that does not come within ``wait_s`` is counted as ``peers: late`` by the
    nav that waited for it — in its ``nav/status`` and its state reply — not by the table."""
    feed = PeerFeed(client_session, "field0", radius_m=0.2, expected=["b1", "b2"], wait_s=0.2)
    log: list[Any] = []
    planner = _Recording(make_planner("pfoa"), log)
    nav = NavInstance(
        client_session, "field0", "b1", planner, "pfoa",  # type: ignore[arg-type]
        goal=(3.0, 1.0), lockstep=True, peer_feed=feed,
    )  # fmt: skip
    statuses: list[dict[str, Any]] = []
    sub = client_session.declare_subscriber(
        keys.robot_key("field0", "b1", "nav_status"),
        lambda s: statuses.append(schemas.decode("nav_status", s.payload.to_bytes())),
    )
    try:
        time.sleep(0.3)  # the subscriptions reach the router
        _put(client_session, "b2", _pose(1, 0.02, 1.0))
        ir = {"tick": 1, "time_s": 0.02, "ranges_m": [2.0] * planner.robot.n_ir}
        for tick, t in ((1, 0.02), (2, 0.04)):  # b2's tick-2 pose never comes
            ir.update(tick=tick, time_s=t)
            client_session.put(
                keys.robot_key("field0", "b1", "ir"), schemas.encode("ir", ir), encoding=_ENC
            )
            _put(client_session, "b1", _pose(tick, t, 0.0))
            assert wait_until(lambda: len(statuses) == tick, 5.0), statuses  # noqa: B023
        assert [s["tick"] for s in statuses] == [1, 2]
        assert statuses[0]["dropped"] == {}  # tick 1: b2's pose was there
        assert statuses[1]["dropped"] == {"peers: late": 1}
        replies = list(client_session.get(keys.robot_key("field0", "b1", "robot_state")))
        state = schemas.decode("state", replies[0].ok.payload.to_bytes())  # type: ignore[union-attr]
        assert state["dropped"] == {"peers: late": 1}
        assert "peers: late" not in feed.drops.snapshot()
    finally:
        sub.undeclare()
        nav.close()
        feed.close()


def test_another_robots_malformed_pose_is_published_in_every_hosted_navs_drops(
    client_session: zenoh.Session,
) -> None:
    """A malformed pose of a robot the process does not host is counted by the peer table,
    and every robot of the process publishes the table's counts (reasons ``peer table: …``)
    in its ``nav/status`` and its state reply, beside its own (which stay empty)."""
    feed = PeerFeed(client_session, "field0", radius_m=0.2, expected=["b1", "b2", "b3"])
    navs = [
        NavInstance(client_session, "field0", rid, make_planner("pfoa"), "pfoa", peer_feed=feed)
        for rid in ("b1", "b3")
    ]
    statuses: list[dict[str, Any]] = []
    sub = client_session.declare_subscriber(
        keys.robot_key("field0", "b1", "nav_status"),
        lambda s: statuses.append(schemas.decode("nav_status", s.payload.to_bytes())),
    )
    want = {"peer table: pose: <payload>: malformed": 1}
    try:
        time.sleep(0.3)  # the subscriptions reach the router
        bad = b"\xc1 not msgpack"
        client_session.put(keys.robot_key("field0", "b2", "pose"), bad, encoding=_ENC)
        assert wait_until(lambda: feed.drops.total == 1, 5.0)
        assert all(nav.drops.total == 0 for nav in navs)
        _put(client_session, "b1", _pose(1, 0.02, 0.0))
        assert wait_until(lambda: len(statuses) == 1, 5.0), statuses
        assert statuses[0]["dropped"] == want
        for rid in ("b1", "b3"):
            key = keys.robot_key("field0", rid, "robot_state")
            replies = [r for r in client_session.get(key, timeout=2.0) if r.ok is not None]
            assert len(replies) == 1, rid
            state = schemas.decode("state", replies[0].ok.payload.to_bytes())  # type: ignore[union-attr]
            assert state["dropped"] == want, (rid, state)
    finally:
        sub.undeclare()
        for nav in navs:
            nav.close()
        feed.close()


def test_a_hosted_ir_only_robots_malformed_pose_is_counted_once_by_its_nav(
    client_session: zenoh.Session,
) -> None:
    """A process hosting a robot whose planner takes peers (b1) and one whose planner does not
    (b2, apf): b2 is hosted, so a malformed pose on its key counts in b2's nav only, once, and
    not in the peer table too (b2's status showed it twice: as its own and as the table's)."""
    feed = PeerFeed(client_session, "field0", radius_m=0.2, expected=["b1", "b2"])
    navs = [
        NavInstance(client_session, "field0", "b1", make_planner("pfoa"), "pfoa", peer_feed=feed),
        NavInstance(client_session, "field0", "b2", make_planner("apf"), "apf", peer_feed=feed),
    ]
    try:
        time.sleep(0.3)  # the subscriptions reach the router
        bad = b"\xc1 not msgpack"
        client_session.put(keys.robot_key("field0", "b2", "pose"), bad, encoding=_ENC)
        assert wait_until(lambda: navs[1].drops.total >= 1, 5.0)
        time.sleep(0.3)  # a second count (the table's) would have come by now
        assert feed.drops.total == 0, feed.drops.snapshot()
        assert navs[1].drops.snapshot() == {"pose: <payload>: malformed": 1}
        assert navs[0]._dropped() == {} and navs[0].drops.total == 0
        # b2 still plans on its own poses, from the table
        _put(client_session, "b2", _pose(1, 0.02, 0.0))
        assert wait_until(lambda: navs[1]._steps == 1, 5.0)
    finally:
        for nav in navs:
            nav.close()
        feed.close()
