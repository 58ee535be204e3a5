"""The planner's own position: the given pose blended with its dead-reckoned commands.

A complementary filter (docs/paper-notes.md P11).  The pose the planner receives with noise on is
the simulator's constant-velocity Kalman estimate over 10 Hz GPS (``estimation``); its process
model (white acceleration, σ 1 m/s²) cannot follow an omni robot that reverses its sideways
velocity within a tick, so during such manoeuvres the estimate lags the robot.  The certainty
grid is registered with that pose, and the gap-filling grid term (P9, P10) reads cells laid down
up to ``grid_rep_max_age_s`` ago at the current pose: a lag that changes between the two moves a
wall's cells toward the robot, where eq. 8's 1/d³ makes them push much harder than the rays say
the wall does (docs/results.md has the measurements).

The filter takes the high frequencies from the robot's own velocity command (which the drive
follows) and the low frequencies from the given pose::

    p⁻ = p + v_cmd·dt;   p = p⁻ + min(1, dt/τ)·(z − p⁻);   ‖p − z‖ ≤ max_offset

``max_offset`` bounds the damage when the command is not followed (a robot blocked or pushed):
the blended position is never farther than that from the given one.
"""

from __future__ import annotations

import math

from pfoa.kinematics import KiwiDrive, body_to_field

__all__ = ["BlendedPosition", "DriveModel", "GivenPosition", "PositionBlend"]


class DriveModel:
    """What the wheels do with a command: they ramp toward it in wheel space, the fastest-changing
    wheel at ``RobotParams.max_wheel_accel_radps2`` (as the simulator's drive does), so a
    reversal of the sideways velocity takes ≈ 0.35 s rather than one tick."""

    __slots__ = ("_accel", "_fwd", "_w")

    def __init__(self, drive: KiwiDrive) -> None:
        # the forward kinematics' vx, vy rows as floats (read once from KiwiDrive.forward)
        cols = [drive.forward(e) for e in ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))]
        self._fwd = ((cols[0][0], cols[1][0], cols[2][0]), (cols[0][1], cols[1][1], cols[2][1]))
        self._accel = drive.robot.max_wheel_accel_radps2
        self._w = (0.0, 0.0, 0.0)

    def reset(self) -> None:
        self._w = (0.0, 0.0, 0.0)

    def advance(
        self, wheels: tuple[float, float, float], yaw_rad: float, dt: float
    ) -> tuple[float, float]:
        """Ramp the modelled wheel speeds toward ``wheels`` for ``dt``: the mean field-frame
        velocity (vx, vy) over that time."""
        w0 = self._w
        diff = (wheels[0] - w0[0], wheels[1] - w0[1], wheels[2] - w0[2])
        peak = max(abs(diff[0]), abs(diff[1]), abs(diff[2]))
        reach = self._accel * dt  # the largest wheel change within dt
        if peak <= 1e-12:
            end = mean = 1.0
        elif reach < peak:  # still ramping at the end
            end, mean = reach / peak, 0.5 * reach / peak
        else:  # reaches the command after peak/accel
            end, mean = 1.0, 1.0 - 0.5 * peak / reach
        self._w = (w0[0] + end * diff[0], w0[1] + end * diff[1], w0[2] + end * diff[2])
        m0, m1, m2 = w0[0] + mean * diff[0], w0[1] + mean * diff[1], w0[2] + mean * diff[2]
        (a0, a1, a2), (b0, b1, b2) = self._fwd
        return body_to_field(a0 * m0 + a1 * m1 + a2 * m2, b0 * m0 + b1 * m1 + b2 * m2, yaw_rad)


class PositionBlend:
    """Position (x, y): dead reckoning of the commanded velocity, pulled toward the measurement."""

    __slots__ = ("_p", "max_offset_m", "tau_s")

    def __init__(self, tau_s: float, max_offset_m: float) -> None:
        if not (math.isfinite(tau_s) and tau_s > 0.0):
            raise ValueError(f"tau_s must be finite and > 0, got {tau_s!r}")
        if not (math.isfinite(max_offset_m) and max_offset_m >= 0.0):
            raise ValueError(f"max_offset_m must be finite and >= 0, got {max_offset_m!r}")
        self.tau_s = tau_s
        self.max_offset_m = max_offset_m
        self._p: tuple[float, float] | None = None

    def reset(self) -> None:
        self._p = None

    def update(
        self, x: float, y: float, v_cmd: tuple[float, float], dt: float
    ) -> tuple[float, float]:
        """The blended position after a step of ``dt`` at ``v_cmd`` (field frame) with the
        measured position (x, y); the first call returns the measurement."""
        if self._p is None:
            self._p = (x, y)
            return self._p
        px = self._p[0] + v_cmd[0] * dt
        py = self._p[1] + v_cmd[1] * dt
        a = min(1.0, dt / self.tau_s)
        ox, oy = (1.0 - a) * (px - x), (1.0 - a) * (py - y)  # offset from the measurement
        r = math.hypot(ox, oy)
        if r > self.max_offset_m:
            s = self.max_offset_m / r
            ox, oy = ox * s, oy * s
        self._p = (x + ox, y + oy)
        return self._p


class GivenPosition:
    """The planner's position is the given pose (``pose_blend_tau_s`` = 0, the default)."""

    __slots__ = ()

    def reset(self) -> None:
        """No memory."""

    def position(
        self, x: float, y: float, last_cmd: tuple[tuple[float, float, float], float], dt: float
    ) -> tuple[float, float]:
        return x, y


class BlendedPosition:
    """The given pose blended with the dead reckoning of the last command (P11)."""

    __slots__ = ("_blend", "_wheels")

    def __init__(self, drive: KiwiDrive, tau_s: float, max_offset_m: float) -> None:
        self._wheels = DriveModel(drive)
        self._blend = PositionBlend(tau_s, max_offset_m)

    def reset(self) -> None:
        self._wheels.reset()
        self._blend.reset()

    def position(
        self, x: float, y: float, last_cmd: tuple[tuple[float, float, float], float], dt: float
    ) -> tuple[float, float]:
        """The blended position, after the last command's wheels (and its yaw) for ``dt``."""
        v_drive = self._wheels.advance(last_cmd[0], last_cmd[1], dt)
        return self._blend.update(x, y, v_drive, dt)
