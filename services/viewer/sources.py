"""Where the console's samples come from: a live field over Zenoh, or a recording / run folder.

Both feed a :class:`~services.viewer.state.FieldState`; the live source also puts goals.
"""

from __future__ import annotations

import bisect
import logging
import math
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import zenoh

import schemas
from schemas import keys
from services.recording import RecordedMessage, read_recording
from services.transport import MSGPACK
from services.viewer.state import LATEST_ONLY, FieldState

__all__ = ["FileSource", "LiveSource", "load_run"]

log = logging.getLogger(__name__)


class LiveSource:
    """Subscribes one field; polls the scenario and the referee's score (both queryables)."""

    live = True

    def __init__(
        self,
        session: zenoh.Session,
        field_name: str,
        state: FieldState,
        *,
        poll_s: float = 1.0,
        goal_confirm_s: float = 2.0,
    ) -> None:
        self.session = session
        self.field = field_name
        self.state = state
        self.goal_confirm_s = goal_confirm_s
        self._closing = threading.Event()
        self._selected: str | None = None
        self._robot_subs: list[zenoh.Subscriber] = []
        p = f"soccer/{field_name}"
        wanted = [
            f"{p}/clock",
            f"{p}/truth",
            f"{p}/contacts",
            f"{p}/referee/events",
            f"{p}/robot/*/goal",
        ]
        self._subs = [session.declare_subscriber(k, self._on_sample) for k in wanted]
        self._started = time.monotonic()
        self._sensor_subs: dict[str, zenoh.Subscriber] = {}
        self._poller = threading.Thread(target=self._poll, args=(poll_s,), daemon=True)
        self._poller.start()

    def _on_sample(self, sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.PUT:
            self.state.feed(str(sample.key_expr), sample.payload.to_bytes(), time.monotonic())

    def _poll(self, period_s: float) -> None:
        score = keys.field_key(self.field, "referee_score")
        scenario = keys.field_key(self.field, "scenario")
        n = 0
        while not self._closing.wait(0.0 if n == 0 else period_s):
            ask = [score] if n % 3 and self.state.scenario is not None else [score, scenario]
            n += 1
            for key in ask:
                try:
                    replies = list(self.session.get(key, timeout=min(period_s, 1.0)))
                except Exception:  # the session is closing
                    return
                for r in replies:
                    if r.ok is not None:
                        self.state.feed(key, r.ok.payload.to_bytes(), time.monotonic())
                        break
            self._adjust_sensors()

    def _adjust_sensors(self) -> None:
        """Subscribe what the page needs and nothing more, as the field turns out to be.

        IR: the navigated robots' (the sim publishes a mover's sensors only when someone
        listens: a viewer should not make it); every robot's when no scenario answers (a field
        of real robots).  Poses: only while no sim truth arrives (real robots)."""
        p = f"soccer/{self.field}/robot"
        scen = self.state.scenario
        waited = time.monotonic() - self._started > 3.0
        want: set[str] = set()
        if scen is not None:
            want |= {f"{p}/{r['id']}/ir" for r in scen.get("robots", []) if r.get("navigated")}
        elif waited:
            want.add(f"{p}/*/ir")
        if waited and time.monotonic() - self.state.last_truth_wall > 2.0:
            want.add(f"{p}/*/pose")
        for key in set(self._sensor_subs) - want:
            self._sensor_subs.pop(key).undeclare()
        for key in want - set(self._sensor_subs):
            self._sensor_subs[key] = self.session.declare_subscriber(key, self._on_sample)

    def select(self, robot: str | None) -> None:
        """Show one robot's planner (its nav/debug and nav/status) — nobody else's costs."""
        if robot == self._selected:
            return
        for s in self._robot_subs:
            s.undeclare()
        self._robot_subs = []
        self._selected = robot
        if robot is not None and keys.is_valid_id(robot):
            self._robot_subs = [
                self.session.declare_subscriber(
                    keys.robot_key(self.field, robot, kind), self._on_sample
                )
                for kind in ("nav_debug", "nav_status")
            ]

    def put_goal(self, robot: str, x_m: float, y_m: float) -> dict[str, Any]:
        """Put a goal on the robot's goal key and wait for its nav to report it.

        A put the ACL denies is dropped by the router without a word, so the confirmation is
        the nav's own ``robot/{id}/state`` (its ``goal``); only then does the page show it."""
        try:
            key = keys.robot_key(self.field, robot, "goal")
            payload = schemas.encode("goal", {"x_m": x_m, "y_m": y_m})
        except (ValueError, schemas.SchemaError) as exc:
            return {"type": "goal_result", "robot": robot, "ok": False, "message": str(exc)}
        # not to this session's own goal subscriber: the page shows a goal once the nav has it
        self.session.put(key, payload, encoding=MSGPACK, allowed_destination=zenoh.Locality.REMOTE)
        state_key = keys.robot_key(self.field, robot, "robot_state")
        deadline = time.monotonic() + self.goal_confirm_s
        last: Any = "no answer"
        while time.monotonic() < deadline:
            for r in self.session.get(
                state_key, timeout=0.5, consolidation=zenoh.ConsolidationMode.NONE
            ):
                if r.ok is None:
                    continue
                try:
                    st = schemas.decode("robot_state", r.ok.payload.to_bytes())
                except schemas.SchemaError:
                    continue
                if st.get("source") != "nav":
                    continue
                last = st.get("goal")
                if isinstance(last, list) and _close(last, (x_m, y_m)):
                    self.state.feed(key, payload, time.monotonic())
                    return {
                        "type": "goal_result",
                        "robot": robot,
                        "ok": True,
                        "x_m": x_m,
                        "y_m": y_m,
                        "message": f"{robot}'s nav took the goal ({x_m:.2f}, {y_m:.2f})",
                    }
            time.sleep(0.1)
        return {
            "type": "goal_result",
            "robot": robot,
            "ok": False,
            "x_m": x_m,
            "y_m": y_m,
            "message": f"refused: {robot}'s nav did not take the goal within "
            f"{self.goal_confirm_s:g} s (its goal: {last}); this principal may not be allowed "
            "to put on the goal key",
        }

    def playback(self) -> None:
        return None

    def control(self, msg: dict[str, Any]) -> None:
        return None

    def advance(self, dt_s: float) -> None:
        return None

    def close(self) -> None:
        self._closing.set()
        self._poller.join(2.0)
        self.select(None)
        for s in [*self._subs, *self._sensor_subs.values()]:
            s.undeclare()


def _close(a: list[Any], b: tuple[float, float]) -> bool:
    return len(a) >= 2 and abs(float(a[0]) - b[0]) < 1e-6 and abs(float(a[1]) - b[1]) < 1e-6


class FileSource:
    """Plays a recording (or a run folder) into the state: play/pause, speed, seek."""

    live = False

    def __init__(self, messages: list[RecordedMessage], state: FieldState, name: str) -> None:
        self.state = state
        self.name = name
        self.messages = messages
        self._kind = [_kind(m.key) for m in messages]
        self._t = _timeline(messages, self._kind)
        self._t0_ns = messages[0].log_time_ns if messages else 0
        self.duration_s = self._t[-1] if self._t else 0.0
        self.position_s = 0.0
        self.playing = True
        self.speed = 1.0
        self._next = 0
        self._sampled = -math.inf
        self.seek(0.0)

    def _feed(self, i: int) -> None:
        m = self.messages[i]
        self.state.feed(m.key, m.payload, (m.log_time_ns - self._t0_ns) / 1e9)  # recorded RTF
        if self._kind[i] == "truth" and self._t[i] - self._sampled >= 0.1:
            self._sampled = self._t[i]
            self.state.absorb()  # a trail point (the page's frames may be coarser)

    def seek(self, t_s: float) -> None:
        t_s = min(max(0.0, t_s), self.duration_s)
        self.state.reset()
        self._sampled = -math.inf
        end = bisect.bisect_right(self._t, t_s)
        begin = bisect.bisect_left(self._t, t_s - self.state.p.trail_s)
        for i in range(end):
            if i >= begin or self._kind[i] not in LATEST_ONLY:
                self._feed(i)
        self._next = end
        self.position_s = t_s

    def advance(self, dt_s: float) -> None:
        if not self.playing:
            return
        t = min(self.duration_s, self.position_s + dt_s * self.speed)
        end = bisect.bisect_right(self._t, t)
        for i in range(self._next, end):
            self._feed(i)
        self._next = end
        self.position_s = t
        if t >= self.duration_s:
            self.playing = False

    def control(self, msg: dict[str, Any]) -> None:
        what = msg.get("type")
        if what == "play":
            if self.position_s >= self.duration_s:
                self.seek(0.0)
            self.playing = True
        elif what == "pause":
            self.playing = False
        elif what == "seek":
            self.seek(float(msg.get("t_s", 0.0)))
        elif what == "speed":
            self.speed = max(0.05, min(50.0, float(msg.get("x", 1.0))))

    def playback(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "duration_s": self.duration_s,
            "position_s": self.position_s,
            "playing": self.playing,
            "speed": self.speed,
        }

    def select(self, robot: str | None) -> None:
        return None

    def put_goal(self, robot: str, x_m: float, y_m: float) -> dict[str, Any]:
        return {
            "type": "goal_result",
            "robot": robot,
            "ok": False,
            "message": "a recording is playing: a goal goes nowhere",
        }

    def close(self) -> None:
        return None


def _timeline(messages: list[RecordedMessage], kinds: list[str | None]) -> list[float]:
    """Each message's place on the slider: the match clock (sim seconds) of the last clock
    message before it — a lockstep match recorded at 6× real time plays at its own pace — or,
    in a recording without a clock, its arrival time.  A clock that starts again (the next
    match) continues the timeline."""
    if "clock" not in kinds:
        t0 = messages[0].log_time_ns if messages else 0
        return [(m.log_time_ns - t0) / 1e9 for m in messages]
    out: list[float] = []
    now, offset, last = 0.0, 0.0, None
    for m, kind in zip(messages, kinds, strict=True):
        if kind == "clock":
            try:
                t = float(schemas.decode("clock", m.payload)["time_s"])
            except schemas.SchemaError:
                t = None
            if t is not None:
                if last is not None and t < last:
                    offset += last
                last = t
                now = offset + t
        out.append(now)
    return out


def _kind(key: str) -> str | None:
    try:
        return schemas.kind_for_key(key)
    except schemas.SchemaError:
        return None


def load_run(path: Path) -> tuple[list[RecordedMessage], str]:
    """The messages of a recording, or of a run folder (its ``match.mcap`` when it has one, else
    its ``trajectory.npz`` and ``results.json`` as truth frames and the scenario)."""
    if path.is_dir():
        if (path / "match.mcap").is_file():
            return list(read_recording(path / "match.mcap")), str(path / "match.mcap")
        return _from_trajectory(path), str(path)
    return list(read_recording(path)), str(path)


def _from_trajectory(run_dir: Path) -> list[RecordedMessage]:
    import json

    from services.sim_service import SimServiceConfig, scenario_info
    from sim.scenarios import load_scenario
    from sim.world import World

    results = json.loads((run_dir / "results.json").read_text())
    sc = load_scenario(results["scenario"])
    seed = int(results.get("seed", 0))
    info = scenario_info(sc, World(sc, seed=seed), SimServiceConfig(scenario=sc, seed=seed))
    info["match_id"] = None  # what the sim answered is not in the folder
    field_name = keys.DEFAULT_FIELD
    out = [
        RecordedMessage(
            keys.field_key(field_name, "scenario"), schemas.encode("scenario", info), 0, 0
        )
    ]
    tr = np.load(run_dir / "trajectory.npz")
    ids = [str(x) for x in tr["robot_ids"]]
    for k, t in enumerate(tr["t_s"]):
        ns = round(float(t) * 1e9)
        tick = int(tr["tick"][k])
        robots = [
            {
                "id": rid,
                "x_m": float(tr["x_m"][k, n]),
                "y_m": float(tr["y_m"][k, n]),
                "yaw_rad": float(tr["yaw_rad"][k, n]),
                "vx_mps": float(tr["vx_mps"][k, n]),
                "vy_mps": float(tr["vy_mps"][k, n]),
                "omega_radps": float(tr["omega_radps"][k, n]),
            }
            for n, rid in enumerate(ids)
        ]
        clock = {"tick": tick, "time_s": float(t), "dt_s": sc.control_dt_s, "mode": "lockstep"}
        out.append(
            RecordedMessage(
                keys.field_key(field_name, "clock"), schemas.encode("clock", clock), ns, ns
            )
        )
        truth = {"tick": tick, "time_s": float(t), "robots": robots}
        out.append(
            RecordedMessage(
                keys.field_key(field_name, "truth"), schemas.encode("truth", truth), ns, ns
            )
        )
    return out
