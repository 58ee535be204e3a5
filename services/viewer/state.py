"""What the field console shows, folded from the samples of one field (no Zenoh, no HTTP here).

``feed`` is called from Zenoh's threads (or a recording's reader) for every sample and only
stores bytes: the latest payload of each high-rate key, every payload of the low-rate ones
(events, goals, contacts, scores, the scenario).  ``snapshot`` decodes what is new, extends the
trails and returns the JSON the page draws — so a fast lockstep match costs the viewer one decode
per key per frame, not one per sample.
"""

from __future__ import annotations

import collections
import math
import threading
from dataclasses import dataclass
from typing import Any

import schemas

__all__ = ["LATEST_ONLY", "FieldState", "StateParams"]

#: kinds of which only the newest sample matters between two frames
LATEST_ONLY = frozenset({"truth", "ir", "pose", "clock", "nav_debug", "nav_status"})


@dataclass(frozen=True)
class StateParams:
    trail_s: float = 8.0  # sim seconds of path behind each robot
    trail_step_s: float = 0.2  # at most one trail point per this much sim time
    flash_s: float = 1.0  # a contact flashes this long (sim time)
    max_events: int = 40  # referee events kept for the page
    rtf_window_s: float = 3.0  # real-time factor over this much wall time
    truth_stale_s: float = 1.0  # use robot/{id}/pose when no truth for this long (real robots)


class _Robot:
    __slots__ = ("goal", "id", "ir", "pose", "pose_t", "trail", "truth_wall")

    def __init__(self, rid: str) -> None:
        self.id = rid
        self.pose: tuple[float, float, float] | None = None
        self.pose_t = 0.0
        self.truth_wall = -math.inf
        self.ir: list[float | None] | None = None
        self.goal: tuple[float, float] | None = None
        self.trail: collections.deque[tuple[float, float, float]] = collections.deque()


class FieldState:
    def __init__(self, field_name: str, params: StateParams | None = None) -> None:
        self.field = field_name
        self.p = params or StateParams()
        self._lock = threading.Lock()
        self.reset()

    def reset(self) -> None:
        with self._lock:
            self._latest: dict[str, tuple[bytes, float]] = {}
            self._log: list[tuple[str, bytes, float]] = []
        self.robots: dict[str, _Robot] = {}
        self.scenario: dict[str, Any] | None = None
        self.scenario_version = 0
        self.clock: dict[str, Any] | None = None
        self.score: dict[str, Any] | None = None
        self.events: collections.deque[dict[str, Any]] = collections.deque(maxlen=self.p.max_events)
        self.flashes: list[dict[str, Any]] = []
        self.debug: dict[str, dict[str, Any]] = {}
        self.status: dict[str, dict[str, Any]] = {}
        self._rtf: collections.deque[tuple[float, float]] = collections.deque()
        self.dropped = 0
        self.samples = 0
        self.last_truth_wall = -math.inf

    # -- any thread ----------------------------------------------------------------------------
    def feed(self, key: str, payload: bytes, wall_s: float) -> None:
        """Store one sample (cheap: no decoding)."""
        try:
            kind = schemas.kind_for_key(key)
        except schemas.SchemaError:
            return
        with self._lock:
            self.samples += 1
            if kind == "truth":
                self.last_truth_wall = wall_s
            if kind in LATEST_ONLY:
                self._latest[key] = (payload, wall_s)
            else:
                self._log.append((key, payload, wall_s))

    # -- the page's thread ---------------------------------------------------------------------
    def _decode(self, key: str, payload: bytes) -> tuple[str, str | None, dict[str, Any]] | None:
        try:
            kind = schemas.kind_for_key(key)
            msg = schemas.decode(kind, payload)
        except schemas.SchemaError:
            self.dropped += 1
            return None
        parts = key.split("/")
        return kind, parts[3] if parts[2] == "robot" else None, msg

    def _robot(self, rid: str) -> _Robot:
        r = self.robots.get(rid)
        if r is None:
            r = self.robots[rid] = _Robot(rid)
        return r

    def absorb(self) -> None:
        """Decode what arrived since the last call and fold it in."""
        with self._lock:
            latest, self._latest = self._latest, {}
            logged, self._log = self._log, []
        for key, payload, wall in logged:
            d = self._decode(key, payload)
            if d is not None:
                self._apply(*d, wall)
        # the clock and truth first: pose and contacts read the robots' places
        order = sorted(latest.items(), key=lambda kv: not kv[0].endswith(("/clock", "/truth")))
        for key, (payload, wall) in order:
            d = self._decode(key, payload)
            if d is not None:
                self._apply(*d, wall)

    def _apply(self, kind: str, rid: str | None, msg: dict[str, Any], wall: float) -> None:
        if kind == "truth":
            t = float(msg["time_s"])
            for tr in msg["robots"]:
                r = self._robot(tr["id"])
                r.truth_wall = wall
                self._place(r, (tr["x_m"], tr["y_m"], tr["yaw_rad"]), t)
        elif kind == "pose" and rid is not None:
            r = self._robot(rid)
            if wall - r.truth_wall > self.p.truth_stale_s:  # a real robot: no sim truth
                self._place(r, (msg["x_m"], msg["y_m"], msg["yaw_rad"]), float(msg["time_s"]))
        elif kind == "ir" and rid is not None:
            self._robot(rid).ir = [x if math.isfinite(x) else None for x in msg["ranges_m"]]
        elif kind == "goal" and rid is not None:
            self._robot(rid).goal = (float(msg["x_m"]), float(msg["y_m"]))
        elif kind == "clock":
            self._on_clock(msg, wall)
        elif kind == "contacts":
            self._on_contacts(msg)
        elif kind == "referee_event":
            self.events.append(
                {k: msg[k] for k in ("id", "kind", "robots", "time_s", "tick", "details")}
            )
        elif kind == "referee_score":
            self.score = msg
        elif kind == "scenario":
            self._on_scenario(msg)
        elif kind == "nav_debug" and rid is not None:
            self.debug[rid] = msg
        elif kind == "nav_status" and rid is not None:
            self.status[rid] = msg

    def _place(self, r: _Robot, pose: tuple[float, float, float], t: float) -> None:
        r.pose = (float(pose[0]), float(pose[1]), float(pose[2]))
        r.pose_t = t
        if r.trail and t < r.trail[-1][2]:  # time went back: a new match or a seek
            r.trail.clear()
        if not r.trail or t - r.trail[-1][2] >= self.p.trail_step_s - 1e-9:
            r.trail.append((r.pose[0], r.pose[1], t))
        while r.trail and r.trail[0][2] < t - self.p.trail_s:
            r.trail.popleft()

    def _on_clock(self, msg: dict[str, Any], wall: float) -> None:
        prev = self.clock
        if prev is not None and float(msg["time_s"]) < float(prev["time_s"]):
            self._rtf.clear()
        self.clock = msg
        self._rtf.append((wall, float(msg["time_s"])))
        while len(self._rtf) > 2 and self._rtf[0][0] < wall - self.p.rtf_window_s:
            self._rtf.popleft()

    def _on_contacts(self, msg: dict[str, Any]) -> None:
        for ev in msg["events"]:
            if ev["kind"] != "begin":
                continue
            pts = [
                self.robots[s].pose
                for s in (ev["a"], ev["b"])
                if s in self.robots and self.robots[s].pose is not None
            ]
            if not pts:
                continue
            x = sum(p[0] for p in pts if p) / len(pts)
            y = sum(p[1] for p in pts if p) / len(pts)
            self.flashes.append(
                {
                    "x_m": x,
                    "y_m": y,
                    "time_s": float(ev["time_s"]),
                    "a": ev["a"],
                    "b": ev["b"],
                    "rel_speed_mps": float(ev["rel_speed_mps"]),
                }
            )

    def _on_scenario(self, msg: dict[str, Any]) -> None:
        shown = {k: v for k, v in msg.items() if k != "toml"}
        if shown == self.scenario:
            return
        self.scenario = shown
        self.scenario_version += 1
        for r in msg.get("robots", []):
            robot = self._robot(r["id"])
            if robot.goal is None and r.get("goal") is not None:
                robot.goal = (float(r["goal"][0]), float(r["goal"][1]))

    @property
    def rtf(self) -> float | None:
        """Sim seconds per wall second over the last few seconds (None before two clocks)."""
        if len(self._rtf) < 2:
            return None
        (w0, t0), (w1, t1) = self._rtf[0], self._rtf[-1]
        return (t1 - t0) / (w1 - w0) if w1 > w0 else None

    def snapshot(self, selected: str | None = None) -> dict[str, Any]:
        """The JSON the page draws (the scenario is sent separately, when it changes)."""
        self.absorb()
        now = float(self.clock["time_s"]) if self.clock else None
        if now is not None:
            self.flashes = [f for f in self.flashes if now - self.p.flash_s <= f["time_s"] <= now]
        info = {r["id"]: r for r in (self.scenario or {}).get("robots", [])}
        robots = []
        for rid in sorted(self.robots):
            r = self.robots[rid]
            if r.pose is None:
                continue
            ri = info.get(rid, {})
            robots.append(
                {
                    "id": rid,
                    "team": ri.get("team"),
                    "navigated": bool(ri.get("navigated", True)),
                    "x_m": r.pose[0],
                    "y_m": r.pose[1],
                    "yaw_rad": r.pose[2],
                    "ir_m": r.ir,
                    "goal": list(r.goal) if r.goal else None,
                    "trail": [[round(x, 3), round(y, 3), round(t, 2)] for x, y, t in r.trail],
                }
            )
        rtf = self.rtf
        return {
            "type": "state",
            "field": self.field,
            "scenario_version": self.scenario_version,
            "clock": self.clock,
            "rtf": round(rtf, 3) if rtf is not None else None,
            "robots": robots,
            "contacts": self.flashes,
            "score": self.score,
            "events": list(self.events),
            "selected": selected,
            "debug": self.debug.get(selected) if selected else None,
            "status": self.status.get(selected) if selected else None,
            "dropped": self.dropped,
        }
