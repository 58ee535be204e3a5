"""The simulator service's publishing observer: one tick of the world out onto Zenoh.

:class:`FieldPublisher` is a :class:`sim.loop.Observer`; at every tick (before the commands
are asked for) it publishes the field's ``clock``, each robot's ``imu``, ``gps`` (when a fix is
due), ``ir`` and ``pose``, then the field's ``truth`` and ``contacts``.  In realtime a robot's
pose comes after its other sensors (a nav plans on each pose, with the IR it has).  In lockstep
every robot's pose comes first and then each robot's other sensors: a nav plans tick k once it
holds its robot's IR and pose and every peer's pose, so with the poses out first each nav can
plan as soon as its own IR arrives, while the simulator is still publishing the others' (with
the pose last per robot, no nav could plan before the last robot's pose was out).  What a nav
plans on is the same in both orders; it logs the truth frame and the contact events for the catch-up
queries and keeps each robot's truth for its ``state`` reply.  A robot's sensor message is
encoded only when someone listens (raw gps/imu are for localize and tools; movers' sensors
often go unheard).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import zenoh

import schemas
from schemas import keys
from services.transport import MatchingFlag, declare_msgpack_publisher, put_msg
from sim.loop import Frame, Observer

if TYPE_CHECKING:
    from services.sim_commands import SimCounters
    from services.sim_service import _Logs
    from sim.world import Observation

__all__ = ["SENSOR_KINDS", "FieldPublisher"]

SENSOR_KINDS = ("imu", "gps", "ir", "pose")  # a robot's, in the order they are published


class FieldPublisher(Observer):
    """Publishes each tick; ``clock_fields`` are the clock message's fixed fields."""

    def __init__(
        self,
        session: zenoh.Session,
        field: str,
        robot_ids: tuple[str, ...],
        *,
        logs: _Logs,
        counters: SimCounters,
        clock_fields: Mapping[str, Any],
        poses_first: bool = False,
    ) -> None:
        def pub(key: str) -> zenoh.Publisher:
            return declare_msgpack_publisher(session, key)

        self.robot = {
            (rid, s): pub(keys.robot_key(field, rid, s))
            for rid in robot_ids
            for s in (*SENSOR_KINDS, "goal")
        }
        # whether anyone listens to a robot's sensor, without asking the session every tick
        self.heard = {
            (rid, s): MatchingFlag(self.robot[(rid, s)]) for rid in robot_ids for s in SENSOR_KINDS
        }
        self._flags_closed = False
        self.clock, self.truth, self.contacts = (
            pub(keys.field_key(field, n)) for n in ("clock", "truth", "contacts")
        )
        self.logs = logs
        self.counters = counters
        self.clock_fields = dict(clock_fields)
        self.poses_first = poses_first
        self.last_truth_tick = -1
        self.last_contact_seq = -1

    def close(self) -> None:
        """Undeclare the matching listeners (the publishers go with the session).  The loop
        calls it when it ends, the service again when it leaves; the second call does nothing."""
        if self._flags_closed:
            return
        self._flags_closed = True
        for flag in self.heard.values():
            flag.close()

    def refresh_heard(self) -> None:
        """Read every sensor publisher's matching status now: after waiting for the navs'
        subscriptions, so that tick 0 goes to them whether or not the listeners have run."""
        for flag in self.heard.values():
            flag.refresh()

    def put_clock(
        self, tick: int, time_s: float, *, running: bool, end_reason: str | None = None
    ) -> None:
        msg = {"tick": tick, "time_s": time_s, **self.clock_fields, "running": running}
        if end_reason is not None:  # the last clock of a match: why it ended
            msg["end_reason"] = end_reason
        put_msg(self.clock, "clock", msg)

    def on_frame(self, frame: Frame) -> None:
        tick, t = frame.tick, frame.time_s
        robots: list[dict[str, Any]] = [
            {"id": rid, **_truth_fields(tr)} for rid, tr in frame.truth.items()
        ]
        with self.counters.lock:
            for rid, r in zip(frame.truth, robots, strict=True):
                self.counters.robots[rid].truth = r
        truth_payload = schemas.encode("truth", {"tick": tick, "time_s": t, "robots": robots})
        self.logs.add(tick, truth_payload, frame.contacts)  # logged, and published
        self.last_truth_tick = tick
        if frame.contacts:
            self.last_contact_seq = int(frame.contacts[-1]["seq"])
        self.put_clock(tick, t, running=True)
        if self.poses_first:  # lockstep (the module's docstring)
            for rid, o in frame.obs.items():
                self._put_sensors(rid, tick, t, o, ("pose",))
            for rid, o in frame.obs.items():
                self._put_sensors(rid, tick, t, o, SENSOR_KINDS[:-1])
        else:
            for rid, o in frame.obs.items():
                self._put_sensors(rid, tick, t, o, SENSOR_KINDS)
        self.truth.put(truth_payload)
        if frame.contacts:
            msg = {"tick": tick, "time_s": t, "events": frame.contacts}
            put_msg(self.contacts, "contacts", msg)

    def _put_sensors(
        self, rid: str, tick: int, t: float, o: Observation, kinds: tuple[str, ...]
    ) -> None:
        for kind in kinds:
            if not self.heard[(rid, kind)].matching:
                continue
            body = _SENSOR_BODY[kind](o)
            if body is not None:
                put_msg(self.robot[(rid, kind)], kind, {"tick": tick, "time_s": t, **body})


def _imu(o: Observation) -> dict[str, Any]:
    return {"yaw_rad": o.imu.yaw_rad, "yaw_rate_radps": o.imu.yaw_rate_radps}


def _gps(o: Observation) -> dict[str, Any] | None:
    if o.gps is None:
        return None
    return {"x_m": o.gps.x_m, "y_m": o.gps.y_m, "sigma_m": o.gps.sigma_m}


def _ir(o: Observation) -> dict[str, Any]:
    return {"ranges_m": o.ir_ranges_m.tolist()}


def _pose(o: Observation) -> dict[str, Any]:
    p = o.pose
    return {
        "x_m": p.x_m,
        "y_m": p.y_m,
        "yaw_rad": p.yaw_rad,
        "vx_mps": p.vx_mps,
        "vy_mps": p.vy_mps,
        "cov": [float(v) for v in p.cov.reshape(-1)],
    }


_SENSOR_BODY: dict[str, Callable[[Observation], dict[str, Any] | None]] = {
    "imu": _imu,
    "gps": _gps,
    "ir": _ir,
    "pose": _pose,
}


def _truth_fields(tr: Any) -> dict[str, float]:
    return {
        "x_m": float(tr.x_m),
        "y_m": float(tr.y_m),
        "yaw_rad": float(tr.yaw_rad),
        "vx_mps": float(tr.vx_mps),
        "vy_mps": float(tr.vy_mps),
        "omega_radps": float(tr.omega_radps),
    }
