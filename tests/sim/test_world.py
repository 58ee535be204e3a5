"""World: determinism, drive model (kinematics, limits, traction), tunnelling, API behaviour."""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np
import pytest

from pfoa.robot import RobotParams
from sim.scenario import (
    FieldSpec,
    IrNoise,
    MoverSpec,
    ObstacleSpec,
    RobotSpec,
    Scenario,
    SensorSpec,
)
from sim.world import World


def _scenario(robots: tuple[RobotSpec, ...], **kw: object) -> Scenario:
    base = {
        "name": "t",
        "field": FieldSpec(0.0, 0.0, 8.0, 6.0),
        "robots": robots,
        "sensors": SensorSpec(ir=IrNoise(enabled=True)),
    }
    base.update(kw)
    return Scenario(**base)  # type: ignore[arg-type]


def _busy_scenario() -> Scenario:
    """Crossing robots, a random walker and obstacles: contacts, noise and movers all active."""
    robots = (
        RobotSpec("a", (1.0, 1.0, 0.0), goal=(7.0, 5.0)),
        RobotSpec("b", (7.0, 1.0, math.pi), goal=(1.0, 5.0)),
        RobotSpec("c", (4.0, 5.0, -math.pi / 2), goal=(4.0, 1.0)),
        RobotSpec("m", (4.0, 3.0, 0.0), mover=MoverSpec(kind="random_walk", turn_interval_s=0.7)),
    )
    obstacles = ObstacleSpec(segments=((2.0, 4.0, 3.0, 4.5),), circles=((6.0, 4.0, 0.3),))
    return _scenario(robots, obstacles=obstacles)


def _drive(world: World, ticks: int) -> tuple[np.ndarray, list, list]:
    """Drive the navigated robots with a fixed pattern; record truth, observations, contacts."""
    k = world.kiwi
    cmds = {
        "a": tuple(k.inverse(0.5, 0.3, 0.2)),
        "b": tuple(k.inverse(0.6, 0.0, -0.1)),
        "c": tuple(k.inverse(0.5, 0.1, 0.0)),
    }
    truth, obs, contacts = [], [], []
    for _ in range(ticks):
        o = world.step(cmds)
        truth.append(world.truth_array())
        obs.append({rid: (x.ir_ranges_m.copy(), x.gps, x.imu, x.pose.x_m) for rid, x in o.items()})
        contacts += world.drain_contacts()
    return np.asarray(truth), obs, contacts


def _obs_equal(a: list, b: list) -> bool:
    for oa, ob in zip(a, b, strict=True):
        for rid in oa:
            ira, ga, ia, pa = oa[rid]
            irb, gb, ib, pb = ob[rid]
            if not (np.array_equal(ira, irb) and ga == gb and ia == ib and pa == pb):
                return False
    return True


def test_same_seed_is_bit_identical_and_reset_replays() -> None:
    sc = _busy_scenario()
    w1, w2 = World(sc, seed=11), World(sc, seed=11)
    t1, o1, c1 = _drive(w1, 200)
    t2, o2, c2 = _drive(w2, 200)
    assert np.array_equal(t1, t2)
    assert _obs_equal(o1, o2)
    assert c1 == c2
    assert c1, "the busy scenario should produce contacts"
    w1.reset()  # same seed again
    t3, o3, c3 = _drive(w1, 200)
    assert np.array_equal(t1, t3) and _obs_equal(o1, o3) and c1 == c3


def test_different_seed_differs_when_noise_is_on() -> None:
    sc = _busy_scenario()
    t1, o1, _ = _drive(World(sc, seed=1), 100)
    t2, o2, _ = _drive(World(sc, seed=2), 100)
    assert not _obs_equal(o1, o2)
    assert not np.array_equal(t1, t2)  # the random walker goes elsewhere
    # without noise and without random movers the seed does not matter
    quiet = dc.replace(sc, robots=sc.robots[:3], paper_mode=True)
    q1, p1, _ = _drive(World(quiet, seed=1), 60)
    q2, p2, _ = _drive(World(quiet, seed=2), 60)
    assert np.array_equal(q1, q2) and _obs_equal(p1, p2)


def test_noise_streams_are_per_robot() -> None:
    sc = _busy_scenario()
    two = dc.replace(sc, robots=(sc.robots[0], sc.robots[2]))
    w_all, w_two = World(sc, seed=4), World(two, seed=4)
    gps_all = [w_all.step({})["a"].gps for _ in range(10)]
    gps_two = [w_two.step({})["a"].gps for _ in range(10)]
    assert gps_all == gps_two  # robot "a" sees the same noise whoever else is on the field


def test_body_velocity_follows_kiwi_forward_kinematics_in_the_field_frame() -> None:
    yaw = math.radians(30)
    w = World(_scenario((RobotSpec("a", (4.0, 3.0, yaw)),)), seed=0)
    bx, by, om = 0.3, 0.2, 0.0
    w.step({"a": tuple(w.kiwi.inverse(bx, by, om))})
    for _ in range(10):
        w.step({})  # keeps its last command
    t = w.truth()["a"]
    assert t.vx_mps == pytest.approx(bx * math.cos(yaw) - by * math.sin(yaw), abs=1e-6)
    assert t.vy_mps == pytest.approx(bx * math.sin(yaw) + by * math.cos(yaw), abs=1e-6)
    assert t.yaw_rad == pytest.approx(yaw, abs=1e-9)
    # spin in place: ω from the wheels, the centre stays put
    w.reset()
    w.step({"a": tuple(w.kiwi.inverse(0.0, 0.0, 1.0))})
    for _ in range(20):
        w.step({})
    t = w.truth()["a"]
    assert t.omega_radps == pytest.approx(1.0, abs=1e-6)
    assert math.hypot(t.x_m - 4.0, t.y_m - 3.0) < 1e-6


def test_wheel_speed_and_acceleration_limits() -> None:
    params = RobotParams()
    w = World(_scenario((RobotSpec("a", (2.0, 3.0, 0.0)),)), seed=0)
    huge = tuple(w.kiwi.inverse(5.0, 0.0, 0.0))  # far beyond the wheel limit
    w.step({"a": huge})
    # after one tick (0.05 s) a wheel has gained at most a·t = 60 · 0.05 = 3 rad/s
    assert np.max(np.abs(w.wheel_speeds("a"))) == pytest.approx(
        params.max_wheel_accel_radps2 * 0.05, rel=1e-9
    )
    for _ in range(30):
        w.step({})
    wheels = w.wheel_speeds("a")
    assert np.max(np.abs(wheels)) == pytest.approx(params.max_wheel_speed_radps, rel=1e-9)
    # saturation keeps the direction of travel: still straight ahead, at the limited speed
    vx, vy, om = w.kiwi.forward(wheels)
    t = w.truth()["a"]
    assert abs(vy) < 1e-9 and abs(om) < 1e-9
    assert t.vx_mps == pytest.approx(vx, abs=1e-6) and abs(t.vy_mps) < 1e-6
    assert vx == pytest.approx(params.max_rim_speed_mps / math.cos(math.radians(30)), rel=1e-9)


def test_stop_and_commands_persist() -> None:
    w = World(_scenario((RobotSpec("a", (2.0, 3.0, 0.0)), RobotSpec("b", (5.0, 3.0, 0.0)))))
    fwd = tuple(w.kiwi.inverse(0.4, 0.0, 0.0))
    w.step({"a": fwd, "b": fwd})
    for _ in range(10):
        w.step({"b": fwd})  # a keeps its last command
    assert w.truth()["a"].vx_mps == pytest.approx(0.4, abs=1e-6)
    w.stop("a")
    for _ in range(3):  # 0.4 m/s needs < 0.15 s to stop at the wheel acceleration limit
        w.step({})
    assert abs(w.truth()["a"].vx_mps) < 1e-9
    assert w.truth()["b"].vx_mps == pytest.approx(0.4, abs=1e-6)
    with pytest.raises(KeyError):
        w.step({"nobody": fwd})
    with pytest.raises(ValueError, match="finite"):
        w.step({"a": (1.0, math.nan, 0.0)})
    with pytest.raises(ValueError, match="3 finite"):
        w.step({"a": (1.0, 2.0)})


@pytest.mark.parametrize(
    ("wheel_limit_radps", "thickness_m"),
    [(12.0, 0.002), (100.0, 0.002), (100.0, 0.0)],  # 0.69 m/s; 5.8 m/s (a fast soccer robot)
)
def test_no_tunnelling_through_a_thin_segment_at_top_speed(
    wheel_limit_radps: float, thickness_m: float
) -> None:
    params = RobotParams(max_wheel_speed_radps=wheel_limit_radps, max_wheel_accel_radps2=2000.0)
    sc = _scenario(
        (RobotSpec("a", (1.0, 3.0, 0.0)),),
        field=FieldSpec(0.0, 0.0, 12.0, 6.0),
        obstacles=ObstacleSpec(segments=((4.0, 0.0, 4.0, 6.0),), segment_thickness_m=thickness_m),
        robot=params,
    )
    w = World(sc, seed=0)
    top = w.kiwi.saturate(w.kiwi.inverse(100.0, 0.0, 0.0))
    max_x = 0.0
    speed = 0.0
    for _ in range(120):  # 6 s: reaches the segment and keeps pushing
        w.step({"a": tuple(top)})
        t = w.truth()["a"]
        max_x = max(max_x, t.x_m)
        speed = max(speed, t.vx_mps)
    assert speed == pytest.approx(w.kiwi.forward(top)[0], rel=1e-3)  # really at top speed
    face = 4.0 - thickness_m / 2 - 0.2  # centre x when the disc touches the segment
    assert max_x < face + 0.03  # a transient overlap of < 1 physics step of travel at most
    assert w.truth()["a"].x_m == pytest.approx(face, abs=0.003)  # resting at the face, not through


def test_robots_are_obstacles_and_traction_limits_pushing() -> None:
    # a pushes a parked b: b slides (its wheels slip), a moves slower than commanded
    w = World(_scenario((RobotSpec("a", (2.0, 3.0, 0.0)), RobotSpec("b", (3.0, 3.0, 0.0)))))
    fwd = tuple(w.kiwi.inverse(0.4, 0.0, 0.0))
    for _ in range(60):
        w.step({"a": fwd})
    ta, tb = w.truth()["a"], w.truth()["b"]
    assert tb.x_m - ta.x_m == pytest.approx(0.4, abs=0.01)  # touching, not overlapping
    assert tb.x_m > 3.2  # b was pushed
    # two robots pushing head-on with equal traction stand still
    w = World(_scenario((RobotSpec("a", (2.0, 3.0, 0.0)), RobotSpec("b", (3.0, 3.0, math.pi)))))
    for _ in range(60):
        w.step({"a": fwd, "b": fwd})
    ta, tb = w.truth()["a"], w.truth()["b"]
    assert abs(ta.vx_mps) < 1e-3 and abs(tb.vx_mps) < 1e-3
    assert tb.x_m - ta.x_m == pytest.approx(0.4, abs=0.01)


def test_pose_is_truth_in_paper_mode_and_kalman_otherwise() -> None:
    robots = (RobotSpec("a", (2.0, 3.0, 0.5)),)
    paper = World(_scenario(robots, paper_mode=True))
    obs = paper.step({"a": tuple(paper.kiwi.inverse(0.3, 0.0, 0.0))})["a"]
    t = paper.truth()["a"]
    assert (obs.pose.x_m, obs.pose.y_m, obs.pose.yaw_rad) == (t.x_m, t.y_m, t.yaw_rad)
    assert not np.any(obs.pose.cov)
    assert obs.imu.yaw_rad == t.yaw_rad  # no IMU noise either
    kal = World(_scenario(robots))
    obs = kal.step({})["a"]
    assert obs.pose.x_m != kal.truth()["a"].x_m
    assert np.all(np.diag(obs.pose.cov) > 0.0)
    assert (obs.tick, obs.time_s) == (1, 0.05)


def test_static_map_and_clock() -> None:
    sc = _scenario(
        (RobotSpec("a", (2.0, 3.0, 0.0)),),
        obstacles=ObstacleSpec(
            segments=((1.0, 1.0, 2.0, 1.0),),
            circles=((5.0, 5.0, 0.4),),
            polygons=(((6.0, 1.0), (7.0, 1.0), (7.0, 2.0)),),
        ),
    )
    w = World(sc)
    sm = w.static_map
    assert sm.segments.shape == (4 + 1 + 3, 4)  # walls, the segment, the triangle's edges
    assert sm.circles.tolist() == [[5.0, 5.0, 0.4]]
    assert (w.tick, w.time_s) == (0, 0.0)
    for _ in range(7):
        w.step({})
    assert w.tick == 7 and w.time_s == pytest.approx(0.35)
    assert w.n_substeps == 10
    with pytest.raises(ValueError, match="whole number"):
        World(dc.replace(sc, physics_dt_s=0.003))
    with pytest.raises(ValueError, match="duplicate"):
        World(dc.replace(sc, robots=(sc.robots[0], sc.robots[0])))
    with pytest.raises(
        ValueError, match=r"robot 'a' starts at \(2\.000, 3\.000\) overlapping 'b' by 0\.100"
    ):
        World(dc.replace(sc, robots=(sc.robots[0], RobotSpec("b", (2.3, 3.0, 0.0)))))
    with pytest.raises(ValueError, match=r"overlapping 'wall' by 0\.100 m"):
        World(dc.replace(sc, robots=(RobotSpec("b", (0.1, 3.0, 0.0)),)))
    with pytest.raises(ValueError, match="overlapping 'obstacle:1'"):
        World(dc.replace(sc, robots=(RobotSpec("b", (5.0, 4.5, 0.0)),)))
    World(dc.replace(sc, robots=(RobotSpec("b", (0.2005, 3.0, 0.0)),)))  # touching is fine


def test_truth_to_dict_has_the_message_fields() -> None:
    w = World(_scenario((RobotSpec("a", (2.0, 3.0, 0.0)),)))
    d = w.truth()["a"].to_dict("a")
    assert set(d) == {"id", "x_m", "y_m", "yaw_rad", "vx_mps", "vy_mps", "omega_radps"}


def test_observations_and_truth_fit_the_message_schemas() -> None:
    from schemas.codec import encode

    w = World(_busy_scenario(), seed=0)
    for _ in range(3):
        obs = w.step({})
    tick, t = w.tick, w.time_s
    encode(
        "truth", {"tick": tick, "time_s": t, "robots": [s.to_dict(r) for r, s in w.truth().items()]}
    )
    seen_gps = False
    for _ in range(2):
        for o in obs.values():
            encode("ir", {"tick": o.tick, "time_s": o.time_s, "ranges_m": o.ir_ranges_m.tolist()})
            encode(
                "imu",
                {"tick": o.tick, "time_s": o.time_s, "yaw_rad": o.imu.yaw_rad,
                 "yaw_rate_radps": o.imu.yaw_rate_radps},
            )  # fmt: skip
            p = o.pose
            encode(
                "pose",
                {"tick": o.tick, "time_s": o.time_s, "x_m": p.x_m, "y_m": p.y_m,
                 "yaw_rad": p.yaw_rad, "vx_mps": p.vx_mps, "vy_mps": p.vy_mps,
                 "cov": p.cov_list()},
            )  # fmt: skip
            if o.gps is not None:
                seen_gps = True
                encode(
                    "gps",
                    {"tick": o.tick, "time_s": o.time_s, "x_m": o.gps.x_m, "y_m": o.gps.y_m,
                     "sigma_m": o.gps.sigma_m},
                )  # fmt: skip
        obs = w.step({})
    assert seen_gps


def test_package_exports_resolve_and_sim_never_imports_zenoh() -> None:
    import subprocess
    import sys

    code = (
        "import sys, sim\n"
        "assert 'pymunk' not in sys.modules  # lazy: import sim stays light\n"
        "for n in sim.__all__: getattr(sim, n)\n"
        "import sim.world, sim.runner, sim.metrics, sim.scenarios, sim.recorder\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] == 'zenoh')\n"
        "assert not bad, bad\n"
        "print(len(sim.__all__))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr
    assert int(out.stdout) >= 20


def test_batch_row_fallback_path_gives_the_same_physics() -> None:
    sc = _busy_scenario()
    fast = World(sc, seed=5)
    assert fast._contiguous  # pymunk iterates bodies in insertion order
    slow = World(sc, seed=5)
    slow._contiguous = False  # the general path (row indices), used if that order ever changes
    t1, _, c1 = _drive(fast, 120)
    t2, _, c2 = _drive(slow, 120)
    assert np.array_equal(t1, t2) and c1 == c2


def test_per_body_substeps_equal_the_batch_substeps() -> None:
    """A few robots: each drive body set alone (the fast path for small scenes) gives the same
    physics, observations and contacts to the bit as pymunk's batch read and write."""
    sc = _busy_scenario()  # 4 robots (one a mover), contacts, noise
    per_body = World(sc, seed=5)
    assert per_body._per_body  # the default for a few robots
    batch = World(sc, seed=5)
    batch._per_body = False
    t1, o1, c1 = _drive(per_body, 160)
    t2, o2, c2 = _drive(batch, 160)
    assert c1, "the busy scenario should produce contacts"
    assert np.array_equal(t1, t2) and _obs_equal(o1, o2) and c1 == c2
    assert np.array_equal(per_body._wheel, batch._wheel)
    # and the other way round: many robots default to the batch path
    many = dc.replace(sc, robots=tuple(
        RobotSpec(f"r{i}", (1.0 + 0.9 * (i % 7), 1.0 + 1.2 * (i // 7), 0.1 * i), goal=(4.0, 3.0))
        for i in range(14)
    ))  # fmt: skip
    assert not World(many, seed=0)._per_body
