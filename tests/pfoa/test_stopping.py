"""The stopping cap of the translation law (pfoa.stopping, paper-notes P14)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pfoa import PFOAParams, Planner
from pfoa.context import StepContext
from pfoa.equations import eq8_magnitude
from pfoa.forces import travel_velocity
from pfoa.geometry import StaticMap
from pfoa.sandbox import KinematicWorld
from pfoa.stopping import (
    TranslationLaw,
    goal_braking,
    goal_turn_speed,
    ray_stiffness,
    stopping_speed,
    stopping_velocity,
)

INF = math.inf


def test_ray_stiffness_by_hand() -> None:
    """One ray along +x at d = 0.3 m: |∂m/∂d| = 0.08·(3/0.3 − 2/1.5)/0.3³ = 25.679 (kxx only);
    a reading beyond d₀ adds nothing; one below d_min is taken at d_min."""
    k = ray_stiffness([0.3, 2.0], [1.0, 0.0], [0.0, 1.0], 0.08, 1.5, 0.1)
    assert k == pytest.approx((25.679, 0.0, 0.0), abs=1e-3)
    at_min = 0.08 * (3.0 / 0.1 - 2.0 / 1.5) / 0.1**3
    assert ray_stiffness([0.05], [0.0], [1.0], 0.08, 1.5, 0.1) == pytest.approx((0, 0, at_min))


@settings(max_examples=60)
@given(st.floats(0.1, 1.45), st.floats(-math.pi, math.pi))
def test_ray_stiffness_is_the_derivative_of_eq8(d: float, ang: float) -> None:
    """Along the ray, K·û equals −∂(eq. 8)/∂d (central difference)."""
    ux, uy = math.cos(ang), math.sin(ang)
    kxx, kxy, kyy = ray_stiffness([d], [ux], [uy], 0.08, 1.5, 0.1)
    h = 1e-6
    dm = (eq8_magnitude(d - h, 0.08, 1.5) - eq8_magnitude(d + h, 0.08, 1.5)) / (2 * h)
    assert kxx * ux + kxy * uy == pytest.approx(dm * ux, rel=1e-5, abs=1e-6)
    assert kxy * ux + kyy * uy == pytest.approx(dm * uy, rel=1e-5, abs=1e-6)


def test_stopping_speed_covers_the_distance() -> None:
    """c·dt + c²/2a = Δ; by hand for Δ = 0.0667 m, a = 3, dt = 0.05: c = 3·(√(0.0025 +
    0.0444) − 0.05) = 0.500 m/s."""
    c = stopping_speed(1.0 / 15.0, 3.0, 0.05)
    assert c == pytest.approx(0.5, abs=1e-3)
    assert c * 0.05 + c * c / 6.0 == pytest.approx(1.0 / 15.0)


def test_stopping_velocity_caps_the_stiff_part_only() -> None:
    """F = (5, 1) with K = diag(75, 0): the explicit law 0.6·(5, 1)/|(5, 1)| = (0.5883, 0.1177);
    Δ = 5/75 along x, whose cap is 0.5 m/s (above); y has no stiffness: (0.5, 0.1177)."""
    assert travel_velocity(5.0, 1.0, 0.6, 0.5) == pytest.approx((0.5883, 0.1177), abs=1e-4)
    v = stopping_velocity(5.0, 1.0, (75.0, 0.0, 0.0), 0.6, 0.5, 3.0, 0.05)
    assert v == pytest.approx((0.5, 0.1177), abs=1e-4)
    # the same field turned by 30°: the cap acts along the rotated stiff direction
    c, s = math.cos(math.pi / 6), math.sin(math.pi / 6)
    k = (75.0 * c * c, 75.0 * c * s, 75.0 * s * s)
    vx, vy = stopping_velocity(5.0 * c - s, 5.0 * s + c, k, 0.6, 0.5, 3.0, 0.05)
    assert (vx * c + vy * s, -vx * s + vy * c) == pytest.approx((0.5, 0.1177), abs=1e-4)


@settings(max_examples=80)
@given(
    st.floats(-10, 10),
    st.floats(-10, 10),
    st.floats(0.0, 300.0),
    st.floats(-1.0, 1.0),
    st.floats(0.0, 300.0),
)
def test_stopping_velocity_is_the_explicit_law_without_stiffness_and_never_faster(
    fx: float, fy: float, a: float, r: float, c: float
) -> None:
    explicit = travel_velocity(fx, fy, 0.6, 0.5)
    assert stopping_velocity(fx, fy, (0.0, 0.0, 0.0), 0.6, 0.5, 3.0, 0.05) == explicit
    k = (a, r * math.sqrt(a * c), c)  # positive semi-definite
    vx, vy = stopping_velocity(fx, fy, k, 0.6, 0.5, 3.0, 0.05)
    assert math.hypot(vx, vy) <= math.hypot(*explicit) + 1e-12
    assert vx * fx + vy * fy >= -1e-9  # never against the force


def _corridor_run(cap: bool, width_m: float) -> tuple[float, float, int]:
    """The navigator 6 cm off the middle of a straight corridor for 4 s, the wheels ramped at
    the robot's acceleration limit as in the simulator: (progress m, lateral peak-to-peak over
    the last two thirds m, reversals of the lateral motion there).  Fleet awareness off: its
    moving-obstacle tracker, with no movers here, would only add false tracks that switch the
    cap off while they close in (the still-field rule, tested apart)."""
    h = width_m / 2.0
    world = StaticMap.build([(-0.5, -h, 8.0, -h), (-0.5, h, 8.0, h), (-0.5, -h, -0.5, h)])
    pl = Planner(PFOAParams.navigator({"motion.stopping_cap": cap, "peers.enabled": False}))
    sim = KinematicWorld(world, pl.robot, (0.3, 0.06, 0.0))
    wheels, step = np.zeros(3), pl.robot.max_wheel_accel_radps2 * 0.01
    ys = []
    for _ in range(80):
        target = np.asarray(pl.step(sim.ranges(), sim.pose, (7.5, 0.0), 0.05).wheel_speeds)
        for _ in range(5):  # the simulator's common-scale ramp, 0.01 s substeps
            diff = target - wheels
            peak = float(np.abs(diff).max())
            if peak > 0.0:
                wheels = wheels + diff * min(1.0, step / peak)
            sim.step(wheels, 0.01, substeps=1)
        ys.append(sim.pose[1])
    assert sim.contacts == 0
    tail = np.asarray(ys[len(ys) // 3 :])
    sign = np.sign(np.diff(tail))
    return sim.pose[0] - 0.3, float(np.ptp(tail)), int(np.sum(sign[1:] * sign[:-1] < 0))


@pytest.mark.parametrize("width_m", [0.9, 1.0])
def test_no_lateral_weave_in_a_narrow_corridor(width_m: float) -> None:
    """Without the cap the robot weaves across a 0.9–1.0 m corridor (the wheels' acceleration
    limit cycle) and gains less ground; with it, it runs down the middle."""
    far0, ptp0, flips0 = _corridor_run(False, width_m)
    far1, ptp1, flips1 = _corridor_run(True, width_m)
    assert flips0 >= 5 and ptp0 > 0.03  # the weave, as is
    assert flips1 <= 2 and ptp1 < 0.005
    assert far1 > far0 + 0.2


def test_the_cap_is_not_applied_in_a_field_that_moves() -> None:
    """``still`` False (something moving closes in): the explicit law, whatever the stiffness;
    the explicit law too when the law is built without the cap."""
    ctx = StepContext()
    ctx.ranges_m = np.array([0.15, INF])
    ctx.ray_x, ctx.ray_y, ctx.dt_s = [1.0, 0.0], [0.0, 1.0], 0.05
    capped = TranslationLaw(0.08, 1.5, 0.1, 0.6, 0.5, 3.0, capped=True)
    plain = TranslationLaw(0.08, 1.5, 0.1, 0.6, 0.5, 3.0, capped=False)
    explicit = travel_velocity(-5.0, 1.0, 0.6, 0.5)
    assert capped.velocity(ctx, -5.0, 1.0, 1.0, None) != pytest.approx(explicit)
    assert capped.velocity(ctx, -5.0, 1.0, 1.0, None, still=False) == explicit
    assert plain.velocity(ctx, -5.0, 1.0, 1.0, None) == explicit


def test_goal_braking_by_hand() -> None:
    """ρ = 0.3 m, stop distance 0.1 m, a = 1.5 m/s², dt = 0.05 s: c = 1.5·(√(0.0025 + 0.4/1.5)
    − 0.05) = 0.7032 m/s; full speed at ‖F‖ = min(0.5, ‖F_att‖ = 0.3) = 0.3.  Farther than the
    slowdown radius (‖F_att‖ = 1): 0.5; at the stop distance the limit is 0."""
    full, limit = goal_braking(0.5, 0.3, 0.3, 0.1, 1.5, 0.05)
    assert full == pytest.approx(0.3)
    assert limit == pytest.approx(0.7032, abs=1e-4)
    assert goal_braking(0.5, 1.0, 2.0, 0.1, 1.5, 0.05)[0] == 0.5
    assert goal_braking(0.5, 0.1, 0.1, 0.1, 1.5, 0.05)[1] == 0.0
    assert goal_braking(0.5, 0.05, 0.05, 0.1, 1.5, 0.05)[1] == 0.0  # inside: no speed


def test_goal_braking_in_the_translation_law() -> None:
    """Nothing about, 0.3 m from the goal, F = F_att = 0.3 toward it: P8's law gives 0.6·0.3/0.5 =
    0.36 m/s; with the goal braking full speed (its limit 0.70 m/s does not bind); 0.12 m
    from the goal (limit 1.5·(√(0.0025 + 0.02/0.75) − 0.05) = 0.1812 m/s) that limit."""
    ctx = StepContext()
    ctx.ranges_m = np.array([INF, INF])
    ctx.ray_x, ctx.ray_y, ctx.dt_s = [1.0, 0.0], [0.0, 1.0], 0.05
    plain = TranslationLaw(0.08, 1.5, 0.1, 0.6, 0.5, 3.0, capped=True)
    braking = TranslationLaw(0.08, 1.5, 0.1, 0.6, 0.5, 3.0, capped=True, goal=(0.1, 1.5))
    ctx.f_att_norm, ctx.goal_dist_m = 0.3, 0.3
    assert plain.velocity(ctx, 0.3, 0.0, 1.0, None) == pytest.approx((0.36, 0.0))
    assert braking.velocity(ctx, 0.3, 0.0, 1.0, None) == pytest.approx((0.6, 0.0))
    ctx.f_att_norm, ctx.goal_dist_m = 0.12, 0.12
    assert braking.velocity(ctx, 0.12, 0.0, 1.0, None) == pytest.approx((0.1812, 0.0), abs=1e-4)
    # the repulsion still brakes by the ratio: half the attraction left, half speed
    ctx.f_att_norm, ctx.goal_dist_m = 0.3, 0.3
    assert braking.velocity(ctx, 0.15, 0.0, 1.0, None) == pytest.approx((0.3, 0.0))


def _drive_one_tick(
    sim: KinematicWorld, wheels: np.ndarray, target: np.ndarray, step: float
) -> np.ndarray:
    """One 0.05 s control tick in five 0.01 s physics steps, the wheels ramped toward the
    target by at most ``step`` rad/s a step (as the simulator's drive); the wheels after it."""
    for _ in range(5):
        diff = target - wheels
        peak = float(np.abs(diff).max())
        if peak > 0.0:
            wheels = wheels + diff * min(1.0, step / peak)
        sim.step(wheels, 0.01, substeps=1)
    return wheels


def _arrival_time(braking: bool, cruise: bool = False) -> tuple[float, float]:
    """The navigator alone in an open field, 2.5 m to its goal, the wheels ramped as in the
    simulator: (time until the robot is within the arrival tolerance, its distance from the goal
    when the planner has stopped).  At the 0.6 m/s of every direction unless ``cruise`` (P17)."""
    world = StaticMap.build([(-3.0, -3.0, 6.0, -3.0)])
    pl = Planner(
        PFOAParams.navigator(
            {"motion.goal_braking": braking, "peers.enabled": False, "motion.cruise": cruise}
        )
    )
    sim = KinematicWorld(world, pl.robot, (0.0, 0.0, 0.0))
    wheels, step = np.zeros(3), pl.robot.max_wheel_accel_radps2 * 0.01
    arrived = math.nan
    for k in range(160):
        target = np.asarray(pl.step(sim.ranges(), sim.pose, (2.5, 0.0), 0.05).wheel_speeds)
        wheels = _drive_one_tick(sim, wheels, target, step)
        if math.isnan(arrived) and math.hypot(sim.pose[0] - 2.5, sim.pose[1]) < 0.15:
            arrived = 0.05 * (k + 1)
    return arrived, math.hypot(sim.pose[0] - 2.5, sim.pose[1])


def test_goal_braking_arrives_sooner_and_stops_at_the_goal() -> None:
    """P8's law slows in proportion over the last 0.5 m; braking by the stopping distance
    arrives ≥ 0.3 s sooner over 2.5 m and still comes to rest inside the stop distance."""
    t0, rest0 = _arrival_time(False)
    t1, rest1 = _arrival_time(True)
    assert t1 < t0 - 0.3
    assert rest0 < 0.101 and rest1 < 0.101  # the stop distance, 0.10 m


def test_goal_turn_speed_by_hand() -> None:
    """ω = 1 rad/s, the goal 0.5 m ahead along +y: steering along +x (θ = 90°) v ≤ 1·0.5/2 =
    0.25 m/s; at θ = 30° (sin ½) 0.5 m/s; straight at it no limit; pointing away (θ = 180°,
    sin θ taken as 1) 0.25 m/s."""
    assert goal_turn_speed(0.0, 0.0, 0.5, 1.0) == pytest.approx(0.25)
    assert goal_turn_speed(math.radians(60.0), 0.0, 0.5, 1.0) == pytest.approx(0.5)
    assert goal_turn_speed(math.pi / 2, 0.0, 0.5, 1.0) == INF
    assert goal_turn_speed(-math.pi / 2, 0.0, 0.5, 1.0) == pytest.approx(0.25)


def _from_beside_the_goal(cap: bool) -> tuple[float, float]:
    """The navigator alone, 0.45 m south of its goal, its steering direction along +x (90° off
    the goal's bearing: as a crowd leaves it when it has pushed the robot past its goal), the
    wheels ramped as in the simulator: (time until it is within the arrival tolerance, nan if
    not in 15 s; its largest distance from the goal)."""
    world = StaticMap.build(StaticMap.box(-4.0, -4.0, 4.0, 4.0))
    pl = Planner(PFOAParams.navigator({"motion.goal_turn_cap": cap, "peers.enabled": False}))
    sim = KinematicWorld(world, pl.robot, (0.0, -0.45, 0.0))
    wheels, step = np.zeros(3), pl.robot.max_wheel_accel_radps2 * 0.01
    arrived, far = math.nan, 0.0
    for k in range(300):
        target = np.asarray(pl.step(sim.ranges(), sim.pose, (0.0, 0.0), 0.05).wheel_speeds)
        if k == 0:
            pl._s.modes.state.steer_rad = 0.0  # the rate-limited steering direction, along +x
        wheels = _drive_one_tick(sim, wheels, target, step)
        d = math.hypot(sim.pose[0], sim.pose[1])
        far = max(far, d)
        if math.isnan(arrived) and d < 0.15:
            arrived = 0.05 * (k + 1)
    return arrived, far


def test_the_final_approach_turns_into_the_goal_instead_of_circling_it() -> None:
    """At full speed (0.6 m/s) a direction turning at 1 rad/s has a radius of 0.6 m: from
    0.45 m beside the goal it cannot turn in, the bearing swings round as the robot passes, and
    without the turn's speed limit it circles the goal for the whole 15 s (0.45–0.68 m off);
    with it (v ≤ ω·ρ/(2·sin θ): 0.225 m/s at first) it turns in and arrives in under 3 s,
    never farther than it started."""
    t_off, far_off = _from_beside_the_goal(False)
    t_on, far_on = _from_beside_the_goal(True)
    assert math.isnan(t_off) and far_off > 0.6
    assert t_on < 3.0 and far_on < 0.451
