"""The field's router killed (SIGKILL) and restarted in the middle of a lockstep match.

In the secure profile every service is a Zenoh client, so all traffic stops with the router: the
sim's bounded wait for commands (``--command-timeout``) holds the last commands for the ticks
that are late, the services reconnect by themselves (``connect/retry`` in the rendered configs),
and the referee fills any gap from the sim's ``log/truth`` and ``log/contacts`` queryables.  In
the plain profile the services are peers that also talk directly to each other, so the match
does not even stall; both must end with every arrival scored once.
"""

from __future__ import annotations

import dataclasses
import json
import math
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import zenoh

import schemas
from schemas import keys
from services import secure
from services.match import run_match
from services.procs import ServiceProcess, free_port, wait_port
from services.referee.store import RefereeStore
from services.transport import ZenohEndpoints, make_config
from sim.scenarios import load_scenario

pytestmark = pytest.mark.timeout(150)

F = "field0"
KILL_AT_TICK = 100
OUTAGE_S = 1.0


@pytest.fixture(scope="module")
def profile(tmp_path_factory: pytest.TempPathFactory) -> secure.SecureProfile:
    d = tmp_path_factory.mktemp("restart") / "creds"
    secure.make_credentials(d, secure.Roster(("b1", "y1"), F))
    return secure.load_profile(d)


class _Watcher:
    """A client of the field (the viewer in the secure profile): clock ticks, referee events."""

    def __init__(self, conf: zenoh.Config) -> None:
        self.lock = threading.Lock()
        self.tick = -1
        self.event_ids: list[str] = []
        self.session = zenoh.open(conf)
        self.subs = [
            self.session.declare_subscriber(keys.field_key(F, "clock"), self._on_clock),
            self.session.declare_subscriber(keys.field_key(F, "referee_event"), self._on_event),
        ]

    def _on_clock(self, sample: zenoh.Sample) -> None:
        try:
            tick = int(schemas.decode("clock", sample.payload.to_bytes())["tick"])
        except schemas.SchemaError:
            return
        with self.lock:
            self.tick = max(self.tick, tick)

    def _on_event(self, sample: zenoh.Sample) -> None:
        try:
            ev = schemas.decode("referee_event", sample.payload.to_bytes())
        except schemas.SchemaError:
            return
        with self.lock:
            self.event_ids.append(str(ev["id"]))

    def alive(self) -> set[str]:
        """The liveliness tokens the router knows right now (``service/id``)."""
        prefix = f"soccer/{F}/alive/"
        out = set()
        for r in self.session.liveliness().get(f"{prefix}**", timeout=0.5):
            if r.ok is not None:
                out.add(str(r.ok.key_expr).removeprefix(prefix))
        return out

    def close(self) -> None:
        for s in self.subs:
            s.undeclare()
        self.session.close()


def _start_router(name: str, endpoint: str, log_dir: Path, config: Path | None) -> ServiceProcess:
    args = ["router", "--listen", endpoint, "--field", F]
    if config is not None:
        args += ["--config", str(config)]
    proc = ServiceProcess(name, args, log_dir).start()
    assert wait_port("127.0.0.1", int(endpoint.rsplit(":", 1)[1]), 20, proc.alive), proc.output()
    return proc


@pytest.fixture
def routers() -> Iterator[list[ServiceProcess]]:
    started: list[ServiceProcess] = []
    yield started
    for p in started:
        p.stop()


@pytest.mark.parametrize("kind", ["secure", "plain"])
def test_router_restart_mid_match_loses_nothing_at_the_referee(
    kind: str,
    profile: secure.SecureProfile,
    tmp_path: Path,
    routers: list[ServiceProcess],
) -> None:
    is_secure = kind == "secure"
    endpoint = f"{'tls' if is_secure else 'tcp'}/127.0.0.1:{free_port()}"
    router_conf = profile.router_config if is_secure else None
    log_dir = tmp_path / "logs"
    routers.append(_start_router("router-1", endpoint, log_dir, router_conf))
    watch_conf = make_config(
        ZenohEndpoints(
            mode="client",
            connect=(endpoint,),
            config_file=profile.viewer if is_secure else None,
            extra_json5={
                "connect/retry": '{"period_init_ms": 100, "period_max_ms": 500}',
                "connect/timeout_ms": "10000",
            },
        )
    )
    watcher = _Watcher(watch_conf)
    scenario = dataclasses.replace(load_scenario("soccer-2"), duration_s=30.0)
    out = tmp_path / "match"
    outcome: dict[str, Any] = {}

    sim_args = ("--duration", "30", "--command-timeout", "3", "--wait-nav", "30")
    if not is_secure:
        sim_args += ("--mode", "realtime")

    def match() -> None:
        try:
            run_match(
                scenario,
                seed=7,
                out_dir=out,
                progress=False,
                scenario_ref="soccer-2",
                router=endpoint,
                # plain peers keep their direct links through the outage, so a lockstep match
                # can end before every service is back on the new router: pace it in realtime
                extra_sim_args=sim_args,
                **({"secure": profile.dir} if is_secure else {}),
            )
        except BaseException as exc:  # reported by the test thread
            outcome["error"] = exc

    runner = threading.Thread(target=match, daemon=True)
    runner.start()
    try:
        deadline = time.monotonic() + 60
        while watcher.tick < KILL_AT_TICK and runner.is_alive() and time.monotonic() < deadline:
            time.sleep(0.005)
        assert watcher.tick >= KILL_AT_TICK, f"match did not reach tick {KILL_AT_TICK}: {outcome}"
        routers[0].kill()  # SIGKILL: no goodbye to anyone
        assert routers[0].wait(5) is not None
        killed_at = watcher.tick
        time.sleep(OUTAGE_S)
        routers.append(_start_router("router-2", endpoint, log_dir, router_conf))
        # the services come back to the new router: their liveliness tokens reappear there
        want = {"nav/b1", "nav/y1"}
        seen: set[str] = set()

        def back() -> bool:  # every nav and the referee (it may reconnect after the navs)
            return want <= seen and any(s.startswith("referee/") for s in seen)

        deadline = time.monotonic() + 20
        while not back() and runner.is_alive() and time.monotonic() < deadline:
            seen |= watcher.alive()
            time.sleep(0.1)
        runner.join(120)
        assert not runner.is_alive(), "match did not finish"
    finally:
        watcher.close()
    assert "error" not in outcome, outcome.get("error")
    assert want <= seen, f"services not back on the new router: {seen}"
    assert any(s.startswith("referee/") for s in seen), seen

    res = json.loads((out / "results.json").read_text())
    stats = json.loads((out / "sim_stats.json").read_text())
    score = json.loads((out / "score.json").read_text())
    assert stats["ticks"] > killed_at
    late = sum(stats["late_commands"].values())
    if is_secure:  # everything went through the router: the lockstep sim had to wait
        assert late >= 1, stats
    # every arrival the simulator saw is scored once, at the simulator's time
    navigated = [r for r in res["robots"] if r["navigated"]]
    assert navigated and all(r["reached"] for r in navigated), navigated
    for r in navigated:
        ref = score["robots"][r["id"]]
        assert ref["arrived"], ref
        assert math.isclose(ref["arrival_time_s"], r["time_s"], abs_tol=1e-9), (ref, r)
    assert score["counts"]["arrival"] == len(navigated)
    assert score["duplicates"] == 0
    assert score["truth_tick"] == stats.get("last_truth_tick", stats["ticks"])
    # durable events: unique ids, as many as the score counts; published ones never twice
    with RefereeStore(out / "referee.sqlite") as store:
        events = store.events(score["match_id"])
    ids = [e.id for e in events]
    scored = [e for e in events if e.kind != "match_end"]  # the end scores nothing
    assert len(ids) == len(set(ids))
    assert len(scored) == score["events"] == sum(score["counts"].values())
    assert len(watcher.event_ids) == len(set(watcher.event_ids))
    assert set(watcher.event_ids) <= set(ids)
