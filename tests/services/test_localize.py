"""The localize service over real Zenoh on loopback: it predicts with the robot's ``cmd/wheels``.

A robot shuttles sideways (0.4 m/s, reversing every second; its wheels ramp at the drive's
limit).  The test publishes what the robot would — ``cmd/wheels``, then at the next tick a GPS
fix (10 Hz, σ 0.05 m, seeded) and the IMU — and waits for each to be handled (the ``pose``, or
the service's counts) before the next.  The
service's poses equal a local ``PoseFilter`` fed the same samples with the commands through
``DriveRamp``, and trail the reversals less than the same filter without commands.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
import zenoh

import schemas
from estimation import DriveRamp, PoseFilter, PoseFilterParams
from pfoa.kinematics import KiwiDrive
from pfoa.robot import RobotParams
from schemas import keys
from services.lifecycle import StopFlag
from services.localize import LocalizeConfig, main
from services.transport import ZenohEndpoints, make_config
from tests.services.helpers import wait_alive, wait_until

FIELD = "field0"
RID = "r1"
DT = 0.05
N_TICKS = 80  # 4 s: three reversals
ENC = zenoh.Encoding("application/msgpack")
BLOCK = zenoh.CongestionControl.BLOCK


class _Poses:
    def __init__(self) -> None:
        self.cond = threading.Condition()
        self.by_tick: dict[int, dict[str, Any]] = {}

    def on_pose(self, s: zenoh.Sample) -> None:
        msg = schemas.decode("pose", s.payload.to_bytes())
        with self.cond:
            self.by_tick[int(msg["tick"])] = msg
            self.cond.notify_all()

    def wait(self, tick: int, timeout_s: float) -> dict[str, Any]:
        deadline = time.monotonic() + timeout_s
        with self.cond:
            while tick not in self.by_tick and time.monotonic() < deadline:
                self.cond.wait(deadline - time.monotonic())
            if tick not in self.by_tick:
                raise AssertionError(f"no pose for tick {tick} within {timeout_s} s")
            return self.by_tick[tick]


@pytest.fixture
def localize(router_endpoint: str) -> Iterator[None]:
    """The localize service for r1, in a thread, connected to the router."""
    stop = StopFlag(install_signals=False)
    cfg = LocalizeConfig(
        robots=(RID,), field=FIELD, zenoh=ZenohEndpoints(connect=(router_endpoint,))
    )
    th = threading.Thread(target=main, args=(cfg, stop), daemon=True)
    th.start()
    yield
    stop.set()
    th.join(timeout=10.0)
    assert not th.is_alive()


def _put(session: zenoh.Session, kind: str, msg: dict[str, Any]) -> None:
    key = keys.robot_key(FIELD, RID, kind)
    session.put(key, schemas.encode(kind, msg), encoding=ENC, congestion_control=BLOCK)


def _counts(session: zenoh.Session) -> tuple[int, int] | None:
    """The service's (fixes_received, commands_received), from its ``robot_state`` reply."""
    for r in session.get(keys.robot_key(FIELD, RID, "robot_state"), timeout=5.0):
        if r.ok is not None:
            st = schemas.decode("robot_state", r.ok.payload.to_bytes())
            if st["source"] == "localize":
                return int(st["fixes_received"]), int(st["commands_received"])
    return None


def _acked(session: zenoh.Session, counts: tuple[int, int]) -> None:
    """Wait until the service has handled this many fixes and commands: samples on different
    keys need not be handled in the order they were sent."""
    assert wait_until(lambda: _counts(session) == counts, 10.0), f"not handled: {counts}"


def _truth_step(kiwi: KiwiDrive, state: list[float], wheels: np.ndarray, cmd: np.ndarray) -> None:
    """The robot over one tick: wheels ramp toward ``cmd`` at the limit, in 5 ms substeps."""
    a_step = kiwi.robot.max_wheel_accel_radps2 * 0.005
    for _ in range(10):
        diff = cmd - wheels
        peak = float(np.abs(diff).max())
        if peak > 0.0:
            wheels += diff * min(1.0, a_step / peak)
        vx, vy, w = kiwi.forward(wheels)
        c, s = math.cos(state[2]), math.sin(state[2])
        state[0] += (c * vx - s * vy) * 0.005
        state[1] += (s * vx + c * vy) * 0.005
        state[2] += w * 0.005


@pytest.fixture
def robot_session(router_endpoint: str) -> Iterator[zenoh.Session]:
    """The robot's session, a client of the router."""
    conf = make_config(ZenohEndpoints(mode="client", connect=(router_endpoint,)))
    with zenoh.open(conf) as session:
        yield session


def test_localize_predicts_with_the_wheel_commands(
    localize: None, robot_session: zenoh.Session
) -> None:
    client_session = robot_session
    assert wait_alive(client_session, keys.alive_key(FIELD, "localize", RID), 20.0)
    poses = _Poses()
    sub = client_session.declare_subscriber(keys.robot_key(FIELD, RID, "pose"), poses.on_pose)
    kiwi = KiwiDrive(RobotParams())
    legs = [kiwi.inverse(0.0, v, 0.0) for v in (0.4, -0.4)]
    rng = np.random.default_rng(0)
    ref, ref_cv = PoseFilter(), PoseFilter(PoseFilterParams(use_command=False))
    ramp = DriveRamp(1, kiwi.forward_matrix, kiwi.robot.max_wheel_accel_radps2)
    state, wheels, cmd = [2.0, 1.0, 0.0], np.zeros(3), np.zeros(3)
    errs: dict[str, list[float]] = {"service": [], "ref": [], "cv": []}
    try:
        time.sleep(0.5)  # let the subscriptions meet through the router
        for k in range(N_TICKS + 1):
            t = k * DT
            if k:
                _truth_step(kiwi, state, wheels, cmd)
                u = ramp.advance(cmd, DT)[0]
                ref.predict(DT, (float(u[0]), float(u[1]), float(u[2])))
                ref_cv.predict(DT)
            if k % 2 == 0:
                gx, gy = state[0] + 0.05 * rng.normal(), state[1] + 0.05 * rng.normal()
                _put(client_session, "gps", {"tick": k, "time_s": t, "x_m": gx, "y_m": gy,
                                             "sigma_m": 0.05})  # fmt: skip
                _acked(client_session, (k // 2 + 1, k))
                for f in (ref, ref_cv):
                    f.update_gps(gx, gy, 0.05)
            _put(client_session, "imu", {"tick": k, "time_s": t, "yaw_rad": state[2],
                                         "yaw_rate_radps": 0.0})  # fmt: skip
            for f in (ref, ref_cv):
                f.update_imu(state[2], 0.0)
            got = poses.wait(k, 10.0)
            cmd = kiwi.saturate(legs[(k // 20) % 2])
            _put(client_session, "wheels", {"tick": k, "time_s": t,
                                            "wheel_speeds_radps": cmd.tolist()})  # fmt: skip
            _acked(client_session, ((k + 2) // 2, k + 1))
            e = ref.estimate()
            assert (got["x_m"], got["y_m"], got["vx_mps"], got["vy_mps"]) == pytest.approx(
                (e.x_m, e.y_m, e.vx_mps, e.vy_mps), abs=1e-9
            ), f"tick {k}"
            if k >= 20 and k % 20 < 10:  # the first 0.5 s after each reversal
                c = ref_cv.estimate()
                errs["service"].append(math.hypot(got["x_m"] - state[0], got["y_m"] - state[1]))
                errs["cv"].append(math.hypot(c.x_m - state[0], c.y_m - state[1]))
    finally:
        sub.undeclare()
    assert np.mean(errs["service"]) < 0.5 * np.mean(errs["cv"])


def test_main_closes_every_localizer_when_one_close_fails(
    router_endpoint: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """At the stop, r2's close raises: r3 (built after it) and r1 (before it) are closed all
    the same, newest first, and the close's error propagates out of ``main``."""
    import services.localize as localize_module

    closed: list[str] = []
    real_close = localize_module.RobotLocalizer.close

    def close(self: Any) -> None:
        real_close(self)
        closed.append(self.robot_id)
        if self.robot_id == "r2":
            raise OSError("r2's close failed")

    monkeypatch.setattr(localize_module.RobotLocalizer, "close", close)
    stop = StopFlag(install_signals=False)
    stop.set()
    cfg = LocalizeConfig(
        robots=("r1", "r2", "r3"), field=FIELD, zenoh=ZenohEndpoints(connect=(router_endpoint,))
    )
    with pytest.raises(OSError, match="r2's close failed"):
        main(cfg, stop)
    assert closed == ["r3", "r2", "r1"]


def test_main_closes_the_localizers_built_when_a_later_one_fails(
    router_endpoint: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """r3 cannot be built: r1 and r2 are closed and r3's error propagates."""
    import services.localize as localize_module

    closed: list[str] = []
    real = localize_module.RobotLocalizer

    class Flaky(real):  # type: ignore[misc, valid-type]
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            if args[2] == "r3":
                raise RuntimeError("r3 cannot be built")
            super().__init__(*args, **kwargs)

        def close(self) -> None:
            super().close()
            closed.append(self.robot_id)

    monkeypatch.setattr(localize_module, "RobotLocalizer", Flaky)
    cfg = LocalizeConfig(
        robots=("r1", "r2", "r3"), field=FIELD, zenoh=ZenohEndpoints(connect=(router_endpoint,))
    )
    with pytest.raises(RuntimeError, match="r3 cannot be built"):
        main(cfg, StopFlag(install_signals=False))
    assert closed == ["r2", "r1"]


@pytest.mark.parametrize(
    "fail", [("subscriber", 1), ("subscriber", 3), ("queryable", 1), ("token", 1)]
)
def test_a_failed_localizer_construction_undoes_every_declaration(
    client_session: zenoh.Session, fail: tuple[str, int]
) -> None:
    """A declaration in the constructor raises: those already made are undeclared (the
    pose publisher, the subscriptions, the state queryable) and the error propagates."""
    from services.localize import RobotLocalizer
    from tests.services.test_nav_construction import _Recording

    recording = _Recording(client_session, fail)
    cfg = LocalizeConfig(robots=("r1",), field=FIELD)
    with pytest.raises(RuntimeError, match="cannot be declared"):
        RobotLocalizer(recording, FIELD, "r1", cfg)  # type: ignore[arg-type]
    assert recording.made, "the failure came before anything was declared"
    assert [e.kind for e in recording.made if not e.undeclared] == []


def test_a_localizer_close_undeclares_the_rest_when_one_undeclare_fails(
    client_session: zenoh.Session, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The first subscription's undeclare raises: every other declaration is undeclared all
    the same, and the error propagates."""
    from services.localize import RobotLocalizer
    from tests.services.test_nav_construction import _Entity, _Recording

    recording = _Recording(client_session, None)
    real_undeclare = _Entity.undeclare

    def undeclare(self: _Entity) -> None:
        real_undeclare(self)
        if self is next(e for e in recording.made if e.kind == "subscriber"):
            raise OSError("undeclare failed")

    monkeypatch.setattr(_Entity, "undeclare", undeclare)
    cfg = LocalizeConfig(robots=("r1",), field=FIELD)
    loc = RobotLocalizer(recording, FIELD, "r1", cfg)  # type: ignore[arg-type]
    with pytest.raises(OSError, match="undeclare failed"):
        loc.close()
    assert [e.kind for e in recording.made if not e.undeclared] == []
