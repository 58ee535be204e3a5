"""The field simulator: a pymunk world of kiwi-drive robots, static obstacles and sensors.

::

    world = World(scenario, seed=0)
    obs = world.reset()                      # tick 0 observations, per robot id
    obs = world.step({"b1": (w0, w1, w2)})  # one control tick
    world.truth(); world.drain_contacts(); world.static_map

Timing: one ``step`` is one control tick of ``scenario.control_dt_s``, made of
``round(control_dt_s / physics_dt_s)`` physics steps of ``physics_dt_s``.  Wheel commands are
saturated by a common factor (``KiwiDrive.saturate``); the wheel speeds then ramp towards the
command along a straight line in wheel space, the fastest-changing wheel at
``max_wheel_accel_radps2`` (like saturation, the ramp keeps the direction of travel and v/ω).
Every physics step the wheel speeds go through ``KiwiDrive.forward`` to the body velocity,
rotated by the robot's current yaw into the drive body (see ``sim.bodies`` for the traction
model).  Robots absent from a step's commands keep their last command; movers follow their
script and ignore commands.

Determinism: same scenario + seed → bit-identical state, observations and contacts.  All noise
comes from numpy Generators seeded from (seed, robot id, stream), so a robot's noise does not
depend on which other robots exist.  ``reset(seed=None)`` replays the current seed.

Observations are computed at the end of each tick (and by ``reset``) and kept: ``observe()``
returns them again without drawing noise.  ``pose`` is the Kalman estimate (one filterpy
``KalmanFilter`` over all robots, ``estimation.PoseFilterBank``, predicting with each robot's
commanded velocity as control input: its wheel command ramped by ``estimation.DriveRamp``, through
the forward kinematics), or the true pose with zero covariance when ``sensors.use_kalman_pose`` is
False or in paper mode.

Contacts (``sim.contacts``): ``drain_contacts()`` returns the begin/end events since the last
call; drain every tick (the queue is not bounded).  ``truth()`` wraps yaw to (−π, π];
``truth_array()`` gives pymunk's unwrapped angle.  A scenario whose robots start inside an
obstacle or another robot (by more than 1 mm) is rejected with ``ValueError``.
"""

from __future__ import annotations

import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pymunk
import pymunk.batch as pbatch

from estimation import DriveRamp, PoseEstimate, PoseFilterBank, PoseFilterParams
from pfoa.equations import wrap_angle
from pfoa.geometry import StaticMap
from pfoa.kinematics import KiwiDrive
from sim.bodies import BodyParams, build_static, make_robot
from sim.contacts import STATIC_ORDER, ContactEvent, ContactLog, install_contact_handlers
from sim.movers import Mover, make_mover
from sim.scenario import Scenario
from sim.sensors import GpsFix, GpsModel, ImuModel, ImuReading, IrModel, RayCaster

__all__ = ["Observation", "TruthState", "World"]

FloatArray = npt.NDArray[np.float64]

_BF = pbatch.BodyFields
_GET_FIELDS = _BF.ANGLE | _BF.VELOCITY | _BF.ANGULAR_VELOCITY  # [angle, vx, vy, w]
_SET_FIELDS = _BF.VELOCITY | _BF.ANGULAR_VELOCITY  # [vx, vy, w]
_TRUTH_FIELDS = _BF.ANGLE | _BF.POSITION | _BF.VELOCITY | _BF.ANGULAR_VELOCITY

_STREAM_IR, _STREAM_GPS, _STREAM_IMU, _STREAM_MOVER = 1, 2, 3, 4
# up to this many robots the substeps set each drive body alone (fewer calls than the batch
# API's read and write of every body); more robots go through the batch API
_PER_BODY_MAX_ROBOTS = 6


@dataclass(frozen=True, slots=True)
class TruthState:
    x_m: float
    y_m: float
    yaw_rad: float
    vx_mps: float
    vy_mps: float
    omega_radps: float

    def to_dict(self, robot_id: str) -> dict[str, Any]:
        """One entry of the ``truth`` message's ``robots`` list."""
        return {
            "id": robot_id,
            "x_m": self.x_m,
            "y_m": self.y_m,
            "yaw_rad": self.yaw_rad,
            "vx_mps": self.vx_mps,
            "vy_mps": self.vy_mps,
            "omega_radps": self.omega_radps,
        }


@dataclass(frozen=True)
class Observation:
    """What one robot senses at one tick (all of it is what a real robot would publish)."""

    ir_ranges_m: FloatArray  # (9,), inf beyond d_max, d_min floor; held between IR samples
    ir_fresh: bool  # a new IR sample this tick
    gps: GpsFix | None  # None when no new fix this tick
    imu: ImuReading
    pose: PoseEstimate  # Kalman estimate, or the true pose with zero cov (paper mode)
    tick: int = 0
    time_s: float = 0.0


def _stream_seed(seed: int, robot_id: str, stream: int) -> np.random.SeedSequence:
    """Robot ``robot_id``'s stream ``stream`` of run ``seed`` (any int; taken mod 2**64)."""
    s = seed % (1 << 64)
    return np.random.SeedSequence([s & 0xFFFFFFFF, s >> 32, zlib.crc32(robot_id.encode()), stream])


def _collect_normal(arbiter: pymunk.Arbiter, out: list[tuple[float, float]]) -> None:
    """``Body.each_arbiter`` callback: the body is the arbiter's first side, its normal points
    away from the body; collect the reverse (pointing at the body) of touching contacts."""
    if arbiter.contact_point_set.points:
        n = arbiter.normal
        out.append((-float(n.x), -float(n.y)))


class World:
    """The pymunk field: walls, static obstacles, robots, sensors, Kalman poses and contacts."""

    def __init__(
        self,
        scenario: Scenario,
        seed: int = 0,
        body_params: BodyParams | None = None,
        filter_params: PoseFilterParams | None = None,
    ) -> None:
        ids = scenario.robot_ids
        if len(set(ids)) != len(ids):
            raise ValueError(f"scenario {scenario.name!r}: duplicate robot ids {ids}")
        if not (scenario.physics_dt_s > 0.0 and scenario.control_dt_s > 0.0):
            raise ValueError("physics_dt_s and control_dt_s must be > 0")
        n_sub = round(scenario.control_dt_s / scenario.physics_dt_s)
        if n_sub < 1 or abs(n_sub * scenario.physics_dt_s - scenario.control_dt_s) > 1e-9:
            raise ValueError(
                f"control_dt_s {scenario.control_dt_s} must be a whole number of "
                f"physics_dt_s {scenario.physics_dt_s}"
            )
        self.scenario = scenario
        self.body_params = body_params or BodyParams()
        self.filter_params = filter_params or PoseFilterParams()
        self.n_substeps = n_sub
        self.robot_ids: tuple[str, ...] = ids
        self._index = {rid: i for i, rid in enumerate(ids)}
        self.kiwi = KiwiDrive(scenario.robot)
        # forward kinematics as a matrix (column k = body velocity of unit wheel speed k), so
        # that wheel (N, 3) @ _fwd_T gives every robot's (vx, vy, ω) at once
        self._fwd_T: FloatArray = np.array([self.kiwi.forward(e) for e in np.eye(3)])
        sensors = scenario.sensors
        noisy = not scenario.paper_mode
        self._ir = IrModel(scenario.robot, sensors.ir, noisy and sensors.ir.enabled)
        self._gps = GpsModel(sensors.gps, noisy)
        self._imu = ImuModel(sensors.imu, noisy)
        self._use_kalman = sensors.use_kalman_pose and not scenario.paper_mode
        self._seed = int(seed)
        self._log = ContactLog({})  # replaced by reset()
        self._obs: dict[str, Observation] = {}
        self.reset(seed)

    # ------------------------------------------------------------------ construction
    def reset(self, seed: int | None = None) -> dict[str, Observation]:
        """Rebuild the world at tick 0 (``seed=None``: the current seed) and observe."""
        if seed is not None:
            self._seed = int(seed)
        sc = self.scenario
        bp = self.body_params
        space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        space.iterations = bp.solver_iterations
        space.collision_slop = bp.collision_slop_m
        static = build_static(space, sc.field, sc.obstacles, bp)
        self.static_map: StaticMap = static.static_map
        self._caster = RayCaster(static.rays)
        robots = [make_robot(None, i, r.id, r.start, sc.robot, bp) for i, r in enumerate(sc.robots)]
        # all robot bodies first, then all drive bodies: contiguous rows in the batch buffers
        for rb in robots:
            space.add(rb.body, rb.shape)
        for rb in robots:
            space.add(rb.drive, rb.pivot, rb.gear)
        labels: dict[pymunk.Shape, tuple[str, int]] = {
            s: (lab, STATIC_ORDER) for s, lab in static.labels.items()
        }
        for rb in robots:
            labels[rb.shape] = (rb.robot_id, rb.index)
        self._log.closed = True  # the old space's separate callbacks must not leak in
        log = ContactLog(labels, bp.contact_debounce_s)
        log.normal_ids = frozenset(r.id for r in sc.robots if r.mover is not None)
        install_contact_handlers(space, log)
        self._log = log
        self._space = space
        self._robots = robots
        self._check_start_overlaps(labels)
        n = len(robots)
        # batch rows of robots and drive bodies (native iteration order, mapped by body id)
        ids_buf = pbatch.Buffer()
        pbatch.get_space_bodies(space, _BF.BODY_ID, ids_buf)
        body_ids = np.frombuffer(ids_buf.int_buf(), dtype=np.uintp).tolist()
        row = {bid: k for k, bid in enumerate(body_ids)}
        self._n_bodies = len(body_ids)
        rob_rows = [row[r.body.id] for r in robots]
        drv_rows = [row[r.drive.id] for r in robots]
        self._rob_rows = np.array(rob_rows, dtype=np.intp)
        self._drv_rows = np.array(drv_rows, dtype=np.intp)
        # fast path: bodies iterate as [robots..., drives...] (pymunk keeps insertion order)
        # (then come other bodies, e.g. the static body)
        self._contiguous = rob_rows == list(range(n)) and drv_rows == list(range(n, 2 * n))
        self._robot_bodies = [r.body for r in robots]
        self._drive_bodies = [r.drive for r in robots]
        # each robot's yaw per substep, laid out as the batch path's view of its read buffer
        # (every 4th float), so np.cos/np.sin see the same strides on either path
        self._yaw_buf: FloatArray = np.zeros((n, 4))[:, 0]
        self._per_body = n <= _PER_BODY_MAX_ROBOTS
        self._get_buf = pbatch.Buffer()
        self._vel_out: FloatArray = np.zeros((self._n_bodies, 3))
        self._set_buf = pbatch.Buffer()
        self._set_buf.set_float_buf(self._vel_out.reshape(-1))
        # drive state
        self._cmd: FloatArray = np.zeros((n, 3))
        self._wheel: FloatArray = np.zeros((n, 3))
        # randomness
        s = self._seed
        self._rng_ir = [np.random.default_rng(_stream_seed(s, r.id, _STREAM_IR)) for r in sc.robots]
        self._rng_gps = [
            np.random.default_rng(_stream_seed(s, r.id, _STREAM_GPS)) for r in sc.robots
        ]
        self._rng_imu = [
            np.random.default_rng(_stream_seed(s, r.id, _STREAM_IMU)) for r in sc.robots
        ]
        self._movers: dict[int, Mover] = {}
        for i, spec in enumerate(sc.robots):
            if spec.mover is not None:
                rng = np.random.default_rng(_stream_seed(s, spec.id, _STREAM_MOVER))
                self._movers[i] = make_mover(spec.mover, float(spec.start[2]), rng)
        # one filterpy KalmanFilter for all robots (same schedule → same covariance)
        self._filters = PoseFilterBank(n, self.filter_params)
        # the filter's model of the wheels (it knows the commands, not the wheels' speeds)
        self._drive_model = DriveRamp(n, self.kiwi.forward_matrix, sc.robot.max_wheel_accel_radps2)
        self._tick = 0
        self._ir_last: FloatArray = np.full((n, sc.robot.n_ir), np.inf)
        self._truth_arr: FloatArray = np.zeros((n, 6))
        self._read_truth()
        self._observe(prev_time_s=None)
        return dict(self._obs)

    def _check_start_overlaps(self, labels: Mapping[pymunk.Shape, tuple[str, int]]) -> None:
        """A robot starting inside an obstacle or another robot would be shot out: reject."""
        tol = 1e-3
        for rb in self._robots:
            for hit in self._space.shape_query(rb.shape):
                pts = hit.contact_point_set.points
                depth = -min((p.distance for p in pts), default=0.0)
                if depth > tol and hit.shape is not None:
                    other = labels.get(hit.shape, ("?", 0))[0]
                    x, y = rb.body.position
                    raise ValueError(
                        f"scenario {self.scenario.name!r}: robot {rb.robot_id!r} starts at "
                        f"({x:.3f}, {y:.3f}) overlapping {other!r} by {depth:.3f} m"
                    )

    # ------------------------------------------------------------------ properties
    @property
    def tick(self) -> int:
        return self._tick

    @property
    def time_s(self) -> float:
        return self._tick * self.n_substeps * self.scenario.physics_dt_s

    @property
    def space(self) -> pymunk.Space:
        return self._space

    @property
    def seed(self) -> int:
        return self._seed

    def _time_of_substep(self, k: int) -> float:
        return k * self.scenario.physics_dt_s

    # ------------------------------------------------------------------ control
    def set_command(self, robot_id: str, wheel_speeds_radps: Sequence[float]) -> None:
        i = self._index[robot_id]
        w = np.asarray(wheel_speeds_radps, dtype=np.float64).reshape(-1)
        if w.shape != (3,) or not np.all(np.isfinite(w)):
            raise ValueError(f"robot {robot_id!r}: need 3 finite wheel speeds, got {w.tolist()}")
        self._cmd[i] = self.kiwi.saturate(w)

    def _set_commands(self, wheel_cmds: Mapping[str, Sequence[float]]) -> None:
        rows: list[int] = []
        values: list[Sequence[float]] = []
        movers = self._movers
        for rid, w in wheel_cmds.items():
            i = self._index[rid]
            if i in movers:
                continue
            rows.append(i)
            values.append(w)
        if not rows:
            return
        try:
            w_arr = np.asarray(values, dtype=np.float64)
        except ValueError as exc:
            raise ValueError(f"wheel commands must be 3 finite floats each: {exc}") from None
        if w_arr.shape != (len(rows), 3) or not np.all(np.isfinite(w_arr)):
            bad = [
                rid
                for rid, w in wheel_cmds.items()
                if np.asarray(w, dtype=np.float64).shape != (3,)
                or not np.all(np.isfinite(np.asarray(w, dtype=np.float64)))
            ]
            raise ValueError(f"robots {bad}: need 3 finite wheel speeds each")
        peak = np.abs(w_arr).max(axis=1, keepdims=True)
        limit = self.scenario.robot.max_wheel_speed_radps
        scale = np.where(peak > limit, limit / np.where(peak > 0.0, peak, 1.0), 1.0)
        self._cmd[np.asarray(rows)] = w_arr * scale

    def stop(self, robot_id: str) -> None:
        """Zero command (watchdog); the wheels still decelerate at their limit."""
        self._cmd[self._index[robot_id]] = 0.0

    def wheel_speeds(self, robot_id: str) -> FloatArray:
        """The wheels' actual (ramped) speeds, rad/s."""
        out: FloatArray = self._wheel[self._index[robot_id]].copy()
        return out

    def command_of(self, robot_id: str) -> FloatArray:
        out: FloatArray = self._cmd[self._index[robot_id]].copy()
        return out

    def _mover_commands(self) -> None:
        if not self._movers:
            return
        began = self._log.take_normals()  # contacts that began (and may have ended) last tick
        t = self.time_s
        for i, mover in self._movers.items():
            x, y, yaw = self._truth_arr[i, 0:3]
            normals = list(began.get(self.robot_ids[i], ()))
            self._robots[i].body.each_arbiter(_collect_normal, normals)  # touching now
            vx, vy, w = mover.command(t, float(x), float(y), float(yaw), normals)
            self._cmd[i] = self.kiwi.wheels_for_field_velocity(vx, vy, w, float(yaw))

    def step(
        self, wheel_cmds: Mapping[str, Sequence[float]] | None = None
    ) -> dict[str, Observation]:
        """Advance one control tick and return the new observations."""
        if wheel_cmds:
            self._set_commands(wheel_cmds)
        self._mover_commands()
        prev_time = self.time_s
        dt = self.scenario.physics_dt_s
        a_step = self.scenario.robot.max_wheel_accel_radps2 * dt
        self._log.tick = self._tick + 1
        k0 = self._tick * self.n_substeps
        if self._per_body:
            self._substeps_per_body(k0, dt, a_step)
        else:
            self._substeps_batch(k0, dt, a_step)
        self._tick += 1
        self._log.flush(self.time_s)
        self._read_truth()
        self._observe(prev_time_s=prev_time)
        return dict(self._obs)

    def _substeps_batch(self, k0: int, dt: float, a_step: float) -> None:
        """The physics substeps of one tick, the drive bodies' velocities set through pymunk's
        batch API (one read and one write of every body per substep): many robots."""
        space, log = self._space, self._log
        get_buf = self._get_buf
        out = self._vel_out
        rob, drv = self._rob_rows, self._drv_rows
        n_bodies = self._n_bodies
        fwd_T = self._fwd_T
        cmd, wheel = self._cmd, self._wheel
        contiguous, n = self._contiguous, len(self._robots)
        bv = wheel @ fwd_T
        for j in range(self.n_substeps):
            if n:
                get_buf.clear()
                pbatch.get_space_bodies(space, _GET_FIELDS, get_buf)
                arr = np.frombuffer(get_buf.float_buf(), dtype=np.float64).reshape(n_bodies, 4)
                diff = cmd - wheel
                if diff.any():
                    # common-scale ramp: the wheel vector moves straight towards the command,
                    # its fastest-changing wheel at the acceleration limit (keeps v/ω)
                    peak = np.abs(diff).max(axis=1, keepdims=True)
                    wheel += diff * np.minimum(1.0, a_step / np.where(peak > 0.0, peak, 1.0))
                    bv = wheel @ fwd_T  # (unchanged wheels: the same product as before)
                if contiguous:
                    yaw = arr[:n, 0]
                    c, s = np.cos(yaw), np.sin(yaw)
                    out[:n] = arr[:n, 1:4]
                    out[n : 2 * n, 0] = c * bv[:, 0] - s * bv[:, 1]
                    out[n : 2 * n, 1] = s * bv[:, 0] + c * bv[:, 1]
                    out[n : 2 * n, 2] = bv[:, 2]
                    out[2 * n :] = arr[2 * n :, 1:4]
                else:
                    yaw = arr[rob, 0]
                    c, s = np.cos(yaw), np.sin(yaw)
                    out[:, :] = arr[:, 1:4]
                    out[drv, 0] = c * bv[:, 0] - s * bv[:, 1]
                    out[drv, 1] = s * bv[:, 0] + c * bv[:, 1]
                    out[drv, 2] = bv[:, 2]
                pbatch.set_space_bodies(space, _SET_FIELDS, self._set_buf)
            log.time_s = self._time_of_substep(k0 + j + 1)
            space.step(dt)

    def _substeps_per_body(self, k0: int, dt: float, a_step: float) -> None:
        """The physics substeps of one tick for a few robots: each robot's yaw read and its
        drive body's velocity set one body at a time, the ramp in Python floats.

        The same numbers as :meth:`_substeps_batch` to the bit (``tests/sim/test_world.py``):
        the ramp and the rotation are the same IEEE operations in the same order (``min``,
        ``max``, ``abs`` are exact); ``np.cos``/``np.sin`` and the forward kinematics' matrix
        product stay numpy calls on arrays of the same shape; the batch write sets the robot
        bodies' own velocities to the values it read, which changes nothing (no body sleeps).
        """
        space, log = self._space, self._log
        bodies = self._robot_bodies
        drives = self._drive_bodies
        fwd_T = self._fwd_T
        wheel = self._wheel
        cmd_l = self._cmd.tolist()
        wheel_l = wheel.tolist()
        yaw = self._yaw_buf
        n = len(bodies)
        bv = (wheel @ fwd_T).tolist()
        for j in range(self.n_substeps):
            if n:
                for i, b in enumerate(bodies):
                    yaw[i] = b.angle
                diff = [
                    [c0 - w0, c1 - w1, c2 - w2]
                    for (c0, c1, c2), (w0, w1, w2) in zip(cmd_l, wheel_l, strict=True)
                ]
                if any(d0 != 0.0 or d1 != 0.0 or d2 != 0.0 for d0, d1, d2 in diff):
                    for i, (d0, d1, d2) in enumerate(diff):
                        peak = max(abs(d0), abs(d1), abs(d2))
                        f = min(1.0, a_step / (peak if peak > 0.0 else 1.0))
                        w = wheel_l[i]
                        w[0] += d0 * f
                        w[1] += d1 * f
                        w[2] += d2 * f
                    wheel[:] = wheel_l
                    bv = (wheel @ fwd_T).tolist()
                cs, sn = np.cos(yaw).tolist(), np.sin(yaw).tolist()
                for i, d in enumerate(drives):
                    c, s = cs[i], sn[i]
                    b0, b1, b2 = bv[i]
                    d.velocity = (c * b0 - s * b1, s * b0 + c * b1)
                    d.angular_velocity = b2
            log.time_s = self._time_of_substep(k0 + j + 1)
            space.step(dt)

    # ------------------------------------------------------------------ state
    def _read_truth(self) -> None:
        buf = pbatch.Buffer()
        pbatch.get_space_bodies(self._space, _TRUTH_FIELDS, buf)
        arr = np.frombuffer(buf.float_buf(), dtype=np.float64).reshape(self._n_bodies, 6)
        # record: [angle, x, y, vx, vy, w] -> truth [x, y, yaw, vx, vy, w]
        rows = arr[self._rob_rows]
        t = self._truth_arr
        t[:, 0] = rows[:, 1]
        t[:, 1] = rows[:, 2]
        t[:, 2] = rows[:, 0]
        t[:, 3:6] = rows[:, 3:6]

    def truth_array(self) -> FloatArray:
        """(N, 6) copy: x, y, yaw (unwrapped, as pymunk integrates it), vx, vy, ω; robot order."""
        return self._truth_arr.copy()

    def truth(self) -> dict[str, TruthState]:
        out: dict[str, TruthState] = {}
        for rid, (x, y, yaw, vx, vy, w) in zip(
            self.robot_ids, self._truth_arr.tolist(), strict=True
        ):
            out[rid] = TruthState(x, y, wrap_angle(yaw), vx, vy, w)
        return out

    def drain_contacts(self) -> list[ContactEvent]:
        return self._log.drain()

    @property
    def active_contacts(self) -> list[tuple[str, str]]:
        return self._log.active_pairs

    # ------------------------------------------------------------------ sensors
    def observe(self) -> dict[str, Observation]:
        return dict(self._obs)

    def _observe(self, prev_time_s: float | None) -> None:
        sc = self.scenario
        n = len(self._robots)
        t = self.time_s
        tick = self._tick
        truth = self._truth_arr
        ir_fresh = self._ir.fresh(t, prev_time_s)
        if ir_fresh and n:
            origins, dirs, owner = self._ir.rays(truth[:, 0:2], truth[:, 2])
            hits = self._caster.cast(
                origins, dirs, sc.robot.ir_max_range_m, truth[:, 0:2], sc.robot.radius_m, owner
            )
            true_ranges = self._ir.true_ranges(hits, n)
            self._ir_last[:, :] = self._ir.readings(
                true_ranges, self._rng_ir if self._ir.noisy else None
            )
        gps_fresh = self._gps.fresh(t, prev_time_s)
        xy = truth[:, 0:2]
        gps_xy = self._gps.fixes(xy, self._rng_gps) if gps_fresh else None
        sigma = self._gps.sigma_m
        imu_yaw, imu_rate = self._imu.readings(truth[:, 2], truth[:, 5], self._rng_imu)
        imu_sy, imu_sw = self._imu.yaw_sigma_rad, self._imu.yaw_rate_sigma_radps
        if self._use_kalman and n:
            bank = self._filters
            if prev_time_s is not None:  # control input: the modelled drive's body velocity
                u = self._drive_model.advance(self._cmd, sc.control_dt_s)
                bank.predict(sc.control_dt_s, u)
            if gps_xy is not None:
                bank.update_gps_imu(
                    gps_xy[:, 0], gps_xy[:, 1], sigma, imu_yaw, imu_rate, imu_sy, imu_sw
                )
            else:
                bank.update_imu(imu_yaw, imu_rate, imu_sy, imu_sw)
            poses = bank.estimates()
        else:
            zero = np.zeros((3, 3))
            poses = [
                PoseEstimate(x, y, wrap_angle(yaw), vx, vy, zero.copy())
                for x, y, yaw, vx, vy, _ in truth.tolist()
            ]
        gps_list = gps_xy.tolist() if gps_xy is not None else None
        yaw_list, rate_list = imu_yaw.tolist(), imu_rate.tolist()
        obs: dict[str, Observation] = {}
        for i, rid in enumerate(self.robot_ids):
            obs[rid] = Observation(
                ir_ranges_m=self._ir_last[i].copy(),
                ir_fresh=ir_fresh,
                gps=GpsFix(gps_list[i][0], gps_list[i][1], sigma) if gps_list else None,
                imu=ImuReading(yaw_list[i], rate_list[i]),
                pose=poses[i],
                tick=tick,
                time_s=t,
            )
        self._obs = obs
