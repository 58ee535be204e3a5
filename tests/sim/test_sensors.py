"""IR geometry (noise off), IR noise statistics, GPS and IMU noise, sensor rates."""

from __future__ import annotations

import math

import numpy as np
import pymunk
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pfoa.robot import RobotParams
from sim.bodies import BodyParams, build_static
from sim.scenario import (
    FieldSpec,
    GpsNoise,
    ImuNoise,
    IrNoise,
    ObstacleSpec,
    RobotSpec,
    Scenario,
    SensorSpec,
)
from sim.sensors import IrModel, RayCaster
from sim.world import World

INF = math.inf


def _world(
    robots: tuple[RobotSpec, ...],
    field: FieldSpec | None = None,
    obstacles: ObstacleSpec | None = None,
    ir: IrNoise | None = None,
    paper_mode: bool = False,
    control_dt_s: float = 0.05,
    seed: int = 0,
) -> World:
    sc = Scenario(
        name="t",
        field=field or FieldSpec(0.0, 0.0, 3.0, 3.0),
        obstacles=obstacles or ObstacleSpec(),
        robots=robots,
        sensors=SensorSpec(ir=ir or IrNoise(enabled=False)),
        paper_mode=paper_mode,
        control_dt_s=control_dt_s,
    )
    return World(sc, seed=seed)


def test_ir_equals_hand_computed_geometry_in_a_box() -> None:
    # 3 × 3 m box, robot (r = 0.2) at the centre, yaw 0.  Sensor i looks along i·40° from the
    # robot's edge; distance to the wall x = 3 (or y = 3 ...) is 1.5 / |cos| (or |sin|) − 0.2.
    w = _world((RobotSpec("a", (1.5, 1.5, 0.0)),))
    ir = w.observe()["a"].ir_ranges_m
    expected = [
        1.3,  # 0°: 1.5 − 0.2
        1.5 / math.cos(math.radians(40)) - 0.2,  # 40°: wall x = 3 → 1.758
        1.5 / math.sin(math.radians(80)) - 0.2,  # 80°: wall y = 3 → 1.323
        1.5 / math.sin(math.radians(120)) - 0.2,  # 120°: wall y = 3 → 1.532
        1.5 / math.cos(math.radians(20)) - 0.2,  # 160°: wall x = 0 → 1.396
        1.5 / math.cos(math.radians(20)) - 0.2,  # 200°
        1.5 / math.sin(math.radians(120)) - 0.2,  # 240°: wall y = 0
        1.5 / math.sin(math.radians(80)) - 0.2,  # 280°
        1.5 / math.cos(math.radians(40)) - 0.2,  # 320°
    ]
    assert expected[1] == pytest.approx(1.7581, abs=1e-4)
    assert expected[2] == pytest.approx(1.3231, abs=1e-4)
    np.testing.assert_allclose(ir, expected, atol=1e-9)


def test_ir_sees_segments_circles_polygons_and_robots() -> None:
    # big field so the walls are out of range
    field = FieldSpec(-10.0, -10.0, 10.0, 10.0)
    obstacles = ObstacleSpec(
        segments=((1.0, -1.0, 1.0, 1.0),),  # centre line x = 1, thickness 0.05 → face x = 0.975
        circles=((0.0, 1.5, 0.3),),  # straight up (80° is not straight up: see below)
        polygons=(((-1.5, -0.5), (-1.2, -0.5), (-1.2, 0.5), (-1.5, 0.5)),),  # square left
        segment_thickness_m=0.05,
    )
    robots = (
        RobotSpec("a", (0.0, 0.0, 0.0)),
        RobotSpec(
            "b",
            (
                1.5 * math.cos(math.radians(120)),
                1.5 * math.sin(math.radians(120)),
                math.radians(20),
            ),
        ),
    )
    w = _world(robots, field=field, obstacles=obstacles)
    ir = w.observe()["a"].ir_ranges_m
    # 0°: segment face at x = 0.975, sensor at x = 0.2
    assert ir[0] == pytest.approx(0.775, abs=1e-9)
    # 120°: robot b's centre 1.5 m away on the ray: 1.5 − 0.2 (b's radius) − 0.2 (a's edge)
    assert ir[3] == pytest.approx(1.1, abs=1e-9)
    # 160°..200°: the polygon's right face x = −1.2 → (1.2 − 0.2·cos20°)/cos20° = 1.2/cos20° − 0.2
    assert ir[4] == pytest.approx(1.2 / math.cos(math.radians(20)) - 0.2, abs=1e-9)
    assert ir[5] == pytest.approx(1.2 / math.cos(math.radians(20)) - 0.2, abs=1e-9)
    # 80°: ray from the edge point towards the circle at (0, 1.5), r = 0.3
    o = np.array([0.2 * math.cos(math.radians(80)), 0.2 * math.sin(math.radians(80))])
    d = np.array([math.cos(math.radians(80)), math.sin(math.radians(80))])
    p = o - np.array([0.0, 1.5])
    b = p @ d
    t = -b - math.sqrt(b * b - (p @ p - 0.09))
    assert ir[2] == pytest.approx(t, abs=1e-9)
    # 280°: nothing within 2 m
    assert ir[7] == INF
    # robot b (yaw 20°) sees a with sensor 7: 280° + 20° = 300° points back at a
    assert w.observe()["b"].ir_ranges_m[7] == pytest.approx(1.1, abs=1e-9)


def test_ir_floor_and_own_body_and_rotation() -> None:
    # robot 0.05 m from the wall x = 3: sensor 0 reads the d_min floor; yaw 90° turns sensor 0
    w = _world((RobotSpec("a", (2.75, 1.5, 0.0)), RobotSpec("b", (1.5, 0.5, math.pi / 2))))
    ir_a = w.observe()["a"].ir_ranges_m
    assert ir_a[0] == pytest.approx(0.10)  # true 0.05 < d_min
    ir_b = w.observe()["b"].ir_ranges_m
    assert ir_b[0] == INF  # 2.3 m > d_max
    assert ir_b[2] == pytest.approx(1.5 / math.sin(math.radians(80)) - 0.2, abs=1e-9)  # 170°


def test_ray_caster_matches_pymunk_segment_query() -> None:
    rng = np.random.default_rng(7)
    space = pymunk.Space()
    obstacles = ObstacleSpec(
        segments=tuple(tuple(rng.uniform(0.5, 5.5, 4)) for _ in range(6)),  # type: ignore[misc]
        circles=tuple((*rng.uniform(0.5, 5.5, 2), rng.uniform(0.1, 0.5)) for _ in range(4)),
        polygons=(
            ((2.0, 2.0), (3.0, 2.2), (2.6, 3.0)),  # convex
            ((4.0, 4.0), (5.0, 4.0), (5.0, 5.0), (4.6, 4.3)),  # not convex
        ),
    )
    static = build_static(space, FieldSpec(0.0, 0.0, 6.0, 6.0), obstacles, BodyParams())
    caster = RayCaster(static.rays)
    robots = rng.uniform(0.5, 5.5, (5, 2))
    for xy in robots:
        body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        body.position = tuple(xy)
        space.add(body, pymunk.Circle(body, 0.2))
    space.step(1e-6)  # update the spatial index
    k = 4000
    origins = rng.uniform(0.0, 6.0, (k, 2))
    ang = rng.uniform(-math.pi, math.pi, k)
    dirs = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    got = caster.cast(origins, dirs, 2.0, robots, 0.2)
    mismatches = 0
    compared = hits = 0
    for i in range(k):
        o = origins[i]
        if space.point_query_nearest(tuple(o), 0.0, pymunk.ShapeFilter()) is not None:
            continue  # starting inside a shape: pymunk reports the entry at alpha 0 or nothing
        end = o + 2.0 * dirs[i]
        hit = space.segment_query_first(tuple(o), tuple(end), 0.0, pymunk.ShapeFilter())
        want = INF if hit is None else 2.0 * hit.alpha
        compared += 1
        hits += hit is not None
        if not (want == got[i] or abs(want - got[i]) < 1e-6):
            mismatches += 1
    assert mismatches == 0
    assert compared > 3000 and 0.3 < hits / compared < 0.95  # a meaningful mix of hits and misses


def test_ir_noise_mean_spread_and_dropouts() -> None:
    # sensor 0 faces the wall x = 3 perpendicularly from 1.3 m: the ±3° cone rays are longer
    # (1.3 / cos 3°), so the cone minimum is the central ray and the mean stays at 1.3
    noise = IrNoise(enabled=True)
    w = _world((RobotSpec("a", (1.5, 1.5, 0.0)),), ir=noise, control_dt_s=0.04)
    n = 3000
    s0 = []
    readings = []
    for _ in range(n):
        obs = w.step({})["a"]
        assert obs.ir_fresh  # 26 Hz > 25 Hz ticks: a new sample every tick
        s0.append(obs.ir_ranges_m[0])
        readings.append(obs.ir_ranges_m)
    r = np.asarray(readings)
    drop = np.isinf(r[:, [0, 1, 2, 3, 4, 5, 6, 7, 8]])  # all 9 true ranges are < 2 m here
    p = noise.dropout_prob
    assert abs(drop.mean() - p) < 4.0 * math.sqrt(p * (1 - p) / drop.size)
    x = np.asarray(s0)
    x = x[np.isfinite(x)]
    sigma = noise.sigma0_m + noise.sigma_k_per_m * 1.3**2  # 0.0388 m
    assert abs(x.mean() - 1.3) < 4.0 * sigma / math.sqrt(x.size)
    assert x.std() == pytest.approx(sigma, rel=0.08)


def test_ir_noise_off_in_paper_mode_and_when_disabled() -> None:
    for kwargs in ({"ir": IrNoise(enabled=True), "paper_mode": True}, {"ir": IrNoise()}):
        w = _world((RobotSpec("a", (1.5, 1.5, 0.0)),), **kwargs)  # type: ignore[arg-type]
        for _ in range(50):
            ir = w.step({})["a"].ir_ranges_m
            assert ir[0] == pytest.approx(1.3, abs=1e-9)


def test_ir_cone_sees_a_post_beside_the_central_ray() -> None:
    # a thin post 2.5° off sensor 0's axis, 1.0 m out: the centre ray misses, a cone ray hits
    noise = IrNoise(enabled=True, sigma0_m=0.0, sigma_k_per_m=0.0, dropout_prob=0.0)
    off = math.radians(2.5)
    post = (0.2 + 1.0 * math.cos(off), 1.0 * math.sin(off), 0.01)
    field = FieldSpec(-5.0, -5.0, 5.0, 5.0)
    obstacles = ObstacleSpec(circles=(post,))
    exact = _world((RobotSpec("a", (0.0, 0.0, 0.0)),), field=field, obstacles=obstacles)
    assert exact.observe()["a"].ir_ranges_m[0] == INF
    coned = _world((RobotSpec("a", (0.0, 0.0, 0.0)),), field=field, obstacles=obstacles, ir=noise)
    assert coned.observe()["a"].ir_ranges_m[0] == pytest.approx(0.99, abs=0.02)


def test_ir_rate_26_hz() -> None:
    w = _world((RobotSpec("a", (1.5, 1.5, 0.0)),), ir=IrNoise(enabled=True), control_dt_s=0.01)
    fresh = [w.step({})["a"].ir_fresh for _ in range(500)]  # 5 s at 100 Hz ticks
    assert sum(fresh) == 130  # 26 Hz × 5 s
    # between samples the last reading is held
    w.reset()
    prev = w.observe()["a"].ir_ranges_m
    for _ in range(100):
        obs = w.step({})["a"]
        if not obs.ir_fresh:
            np.testing.assert_array_equal(obs.ir_ranges_m, prev)
        prev = obs.ir_ranges_m


def test_gps_rate_and_noise_and_imu_noise() -> None:
    sc = Scenario(
        name="t",
        field=FieldSpec(0.0, 0.0, 3.0, 3.0),
        robots=(RobotSpec("a", (1.5, 1.5, 0.3)),),
        sensors=SensorSpec(
            gps=GpsNoise(sigma_m=0.05, rate_hz=10.0), imu=ImuNoise(yaw_sigma_rad=0.02)
        ),
    )
    w = World(sc, seed=3)
    fixes, yaws, rates = [], [], []
    ticks = 2000
    for k in range(ticks):
        obs = w.step({})["a"]
        assert (obs.gps is not None) == ((k + 1) % 2 == 0)  # 10 Hz at 20 Hz ticks
        if obs.gps is not None:
            assert obs.gps.sigma_m == 0.05
            fixes.append((obs.gps.x_m, obs.gps.y_m))
        yaws.append(obs.imu.yaw_rad)
        rates.append(obs.imu.yaw_rate_radps)
    f = np.asarray(fixes) - np.array([1.5, 1.5])
    assert abs(f.mean()) < 4 * 0.05 / math.sqrt(f.size)
    assert f.std() == pytest.approx(0.05, rel=0.08)
    assert np.std(yaws) == pytest.approx(0.02, rel=0.08)
    assert np.mean(yaws) == pytest.approx(0.3, abs=0.003)
    assert np.std(rates) == pytest.approx(0.01, rel=0.08)


def test_ir_model_readings_floor_and_range() -> None:
    m = IrModel(RobotParams(), IrNoise(), noisy=False)
    out = m.reading(np.array([0.0, 0.05, 0.1, 1.0, 2.0, 2.0001, INF, 0.5, 1.99]), None)
    np.testing.assert_array_equal(out, [0.1, 0.1, 0.1, 1.0, 2.0, INF, INF, 0.5, 1.99])


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.one_of(st.floats(0.0, 5.0), st.just(INF)),
        min_size=9,
        max_size=9,
    ),
    st.integers(0, 2**32 - 1),
)
def test_ir_readings_are_always_in_range_or_inf(true: list[float], seed: int) -> None:
    params = RobotParams()
    for noisy in (False, True):
        m = IrModel(params, IrNoise(enabled=True), noisy=noisy)
        out = m.reading(np.asarray(true), np.random.default_rng(seed))
        finite = out[np.isfinite(out)]
        assert out.shape == (9,)
        assert np.all(finite >= params.ir_min_range_m) and np.all(finite <= params.ir_max_range_m)
        assert not np.any(np.isnan(out))
        if not noisy:  # exact: inf exactly where the truth is beyond d_max
            np.testing.assert_array_equal(np.isinf(out), np.asarray(true) > params.ir_max_range_m)


def _bits(a: np.ndarray) -> bytes:
    return np.ascontiguousarray(a, dtype=np.float64).tobytes()  # tells −0.0 from 0.0


@pytest.mark.parametrize("n_robots", [1, 3])
@pytest.mark.parametrize("cone_rays", [1, 3])
def test_ray_caster_and_rays_equal_the_plain_form_to_the_bit(n_robots: int, cone_rays: int) -> None:
    """``cast`` skips parts that cannot change the answer, ``rays`` reuses the bearing's
    cos/sin for a one-ray cone: both give what the plain form (every part computed,
    ``tests/sim/reference_sensors.py``) gives, bit for bit, including robots pressed into walls
    and capsules, origins inside circles and bearings of exactly zero."""
    from tests.sim.reference_sensors import reference_cast, reference_rays, reference_true_ranges

    rng = np.random.default_rng(11 + n_robots + 10 * cone_rays)
    robot = RobotParams()
    for scene in range(6):
        space = pymunk.Space()
        obstacles = ObstacleSpec(
            segments=tuple(tuple(rng.uniform(0.5, 5.5, 4)) for _ in range(1 + scene % 3 * 3)),  # type: ignore[misc]
            circles=tuple(
                (*rng.uniform(0.5, 5.5, 2), rng.uniform(0.1, 0.5)) for _ in range(scene % 2 * 4)
            ),
            polygons=((((2.0, 2.0), (3.0, 2.2), (2.6, 3.0)),) if scene % 2 else ()),
            segment_thickness_m=float(rng.uniform(0.02, 0.4)),
        )  # fmt: skip
        static = build_static(space, FieldSpec(0.0, 0.0, 6.0, 6.0), obstacles, BodyParams())
        caster = RayCaster(static.rays)
        ir = IrModel(robot, IrNoise(enabled=True, cone_rays=cone_rays), noisy=True)
        for trial in range(40):
            xy = rng.uniform(-0.1, 6.1, (n_robots, 2))  # some in or on the walls
            if trial % 5 == 0:
                xy[0] = static.rays.circles[0, 0:2] if static.rays.circles.size else xy[0]
            yaw = rng.uniform(-4.0, 4.0, n_robots)
            if trial % 4 == 0:
                yaw[0] = (0.0, -0.0, -robot.ir_angles_rad[3], 2 * math.pi)[trial // 4 % 4]
            got_rays = ir.rays(xy, yaw)
            want_rays = reference_rays(ir, xy, yaw)
            for g, w in zip(got_rays, want_rays, strict=True):
                assert g.shape == w.shape and g.tobytes() == w.tobytes()
            origins, dirs, owner = want_rays
            got = caster.cast(origins, dirs, robot.ir_max_range_m, xy, robot.radius_m, owner)
            want = reference_cast(
                caster, origins, dirs, robot.ir_max_range_m, xy, robot.radius_m, owner
            )
            assert _bits(got) == _bits(want)
            got_t = ir.true_ranges(got, n_robots)
            assert _bits(got_t) == _bits(reference_true_ranges(ir, want, n_robots))
            # rays from anywhere (no owner), against the robots as obstacles
            o = rng.uniform(-0.2, 6.2, (50, 2))
            a = rng.uniform(-math.pi, math.pi, 50)
            d = np.stack([np.cos(a), np.sin(a)], axis=1)
            got = caster.cast(o, d, 2.0, xy, robot.radius_m)
            assert _bits(got) == _bits(reference_cast(caster, o, d, 2.0, xy, robot.radius_m))
            got = caster.cast(o, d, 2.0)
            assert _bits(got) == _bits(reference_cast(caster, o, d, 2.0))
