"""The in-process runner, the Recorder and the results files."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest

from pfoa.command import Command, Diagnostics
from pfoa.geometry import StaticMap
from pfoa.interface import PlannerProtocol
from pfoa.kinematics import KiwiDrive
from pfoa.robot import RobotParams
from sim.metrics import max_speed_mps
from sim.recorder import Recorder
from sim.runner import format_table, load_results, run_inproc, write_results
from sim.scenario import RobotSpec, Scenario
from sim.scenarios import parse_scenario

ROBOT_KEYS = {
    "id",
    "reached",
    "time_s",
    "path_length_m",
    "mean_speed_mps",
    "sharp_turns",
    "min_clearance_m",
    "collisions",
    "mean_cv",
    "t_over_tstar",
    "l_over_lstar",
    "angle_over_length_radpm",
    "crash_fouls",
}


class GoStraight:
    """Test-only planner: drive straight at the goal at ``speed`` (no obstacle avoidance)."""

    def __init__(self, robot: RobotParams, speed_mps: float = 0.5) -> None:
        self._robot = robot
        self._drive = KiwiDrive(robot)
        self.speed_mps = speed_mps
        self.steps = 0

    @property
    def robot(self) -> RobotParams:
        return self._robot

    def step(
        self, ranges_m: Sequence[float], pose: Sequence[float], goal: Sequence[float], dt: float
    ) -> Command:
        assert len(ranges_m) == self._robot.n_ir
        self.steps += 1
        dx, dy = goal[0] - pose[0], goal[1] - pose[1]
        d = math.hypot(dx, dy)
        v = min(self.speed_mps, d / 0.5)
        vx, vy = (v * dx / d, v * dy / d) if d > 0 else (0.0, 0.0)
        w = self._drive.wheels_for_field_velocity(vx, vy, 0.0, pose[2])
        return Command(vx, vy, 0.0, tuple(float(x) for x in w), Diagnostics(cv_self=0.25))

    def reset(self) -> None:
        self.steps = 0


def go_straight(name: str, spec: RobotSpec, sc: Scenario, world_map: StaticMap) -> PlannerProtocol:
    return GoStraight(sc.robot)


OPEN = """
name = "open-two"
duration_s = 30.0
paper_mode = true
[field]
x_min_m = -1.0
y_min_m = -3.0
x_max_m = 7.0
y_max_m = 3.0
[[robots]]
id = "a"
start = [0.0, -1.5]
goal = [5.0, -1.5]
[[robots]]
id = "b"
start = [0.0, 1.5]
goal = [3.0, 1.5]
[[robots]]
id = "m1"
start = [3.0, 0.0]
[robots.mover]
kind = "waypoints"
waypoints = [[5.0, 0.0], [3.0, 0.0]]
speed_mps = 0.3
"""


def test_go_straight_is_a_planner() -> None:
    assert isinstance(GoStraight(RobotParams()), PlannerProtocol)


def test_runner_stops_arrived_robots_and_ends_when_all_arrived(tmp_path: Path) -> None:
    sc = parse_scenario(OPEN)
    res = run_inproc(sc, seed=3, planner_factory=go_straight)
    a, b = res.robot("a"), res.robot("b")
    assert a.reached and b.reached
    # 4.85 m and 2.85 m (arrival within 0.15 m) at 0.5 m/s, plus the acceleration ramp
    assert 9.7 < a.time_s < 10.5
    assert 5.7 < b.time_s < 6.5
    assert res.end_time_s == pytest.approx(a.time_s)  # ended with the last arrival
    assert a.path_length_m == pytest.approx(4.85, abs=0.05)
    assert a.l_star_m == pytest.approx(5.0)
    assert a.t_star_s == pytest.approx(5.0 / max_speed_mps(sc.robot))
    assert a.t_over_tstar == pytest.approx(a.time_s / a.t_star_s)
    assert a.l_over_lstar == pytest.approx(a.path_length_m / 5.0)
    assert a.mean_cv == pytest.approx(0.25)
    assert a.sharp_turns == 0
    assert a.collisions == 0
    mover = res.robot("m1")
    assert mover.reached is None and not mover.navigated and mover.planner is None
    # b stands still once it has arrived: its position changes by < 2 cm after arrival
    traj = res.trajectory
    assert traj is not None
    k = int(np.searchsorted(traj.t_s, b.time_s))
    ib = traj.robot_ids.index("b")
    after = traj.state[k:, ib, 0:2]
    assert np.max(np.hypot(*(after - after[0]).T)) < 0.02
    assert np.all(traj.wheel_speeds_radps[k:, ib] == 0.0)
    arrivals = [e for e in res.events if e["type"] == "arrival"]
    assert [e["robot"] for e in arrivals] == ["b", "a"]


def test_runner_runs_to_the_time_limit_when_a_goal_is_not_reached() -> None:
    text = OPEN.replace("duration_s = 30.0", "duration_s = 3.0")
    res = run_inproc(parse_scenario(text), seed=0, planner_factory=go_straight)
    assert not res.all_arrived
    assert res.ticks == round(3.0 / 0.05)
    a = res.robot("a")
    assert a.reached is False and a.time_s is None and a.t_over_tstar is None
    assert a.final_distance_m == pytest.approx(5.0 - a.path_length_m, abs=0.05)


def test_results_json_fields_and_roundtrip(tmp_path: Path) -> None:
    res = run_inproc(parse_scenario(OPEN), seed=1, planner_factory=go_straight)
    path = write_results(res, tmp_path)
    data = json.loads(path.read_text())
    assert data["scenario"] == "open-two"
    assert data["seed"] == 1
    assert data["planner"] == "pfoa"  # the scenario's planner name (the factory built it)
    assert {r["id"] for r in data["robots"]} == {"a", "b", "m1"}
    for r in data["robots"]:
        assert set(r) >= ROBOT_KEYS
    assert isinstance(data["events"], list) and data["events"]
    assert (tmp_path / "trajectory.npz").is_file()
    with np.load(tmp_path / "trajectory.npz") as npz:
        assert npz["x_m"].shape == (res.ticks, 3)
        assert list(npz["robot_ids"]) == ["a", "b", "m1"]
    back = load_results(tmp_path)
    assert back.to_dict() == res.to_dict()
    assert back.trajectory is not None
    assert np.array_equal(back.trajectory.state, res.trajectory.state)  # type: ignore[union-attr]
    table = format_table(res)
    assert "open-two" in table
    for rid in ("a", "b", "m1"):
        assert any(line.startswith(rid) for line in table.splitlines())


def test_same_seed_gives_identical_results_json(tmp_path: Path) -> None:
    # noise on (IR, GPS, Kalman): the seed matters, and the same seed repeats exactly
    text = OPEN.replace("paper_mode = true", "paper_mode = false\n[sensors.ir]\nenabled = true")
    sc = parse_scenario(text)
    p1 = write_results(run_inproc(sc, seed=7, planner_factory=go_straight), tmp_path / "one")
    p2 = write_results(run_inproc(sc, seed=7, planner_factory=go_straight), tmp_path / "two")
    p3 = write_results(run_inproc(sc, seed=8, planner_factory=go_straight), tmp_path / "three")
    assert p1.read_bytes() == p2.read_bytes()
    assert p1.read_bytes() != p3.read_bytes()


def test_recorder_on_a_hand_made_run() -> None:
    sc = parse_scenario(
        """
name = "hand"
arrival_tolerance_m = 0.15
[obstacles]
segments = [[2.0, 1.0, 2.0, 3.0]]
segment_thickness_m = 0.1
[[robots]]
id = "a"
start = [0.0, 0.0]
goal = [4.0, 0.0]
[[robots]]
id = "b"
start = [0.0, 2.0]
goal = [1.0, 2.0]
"""
    )
    rec = Recorder(sc, seed=0)
    dt = 0.05
    contact = {
        "seq": 1,
        "kind": "begin",
        "a": "a",
        "b": "b",
        "tick": 0,
        "time_s": 0.0,
        "rel_speed_mps": 1.7,
        "impulse_ns": 0.2,
        "va_mps": [1.7, 0.0],
        "vb_mps": [0.0, 0.0],
    }
    wall = {**contact, "seq": 2, "b": "wall", "rel_speed_mps": 0.3}
    for k in range(81):  # a: 0.5 m/s along y = 0 → arrives at x = 3.85 (tick 77); b stays
        x = 0.05 * k
        truth = {
            "a": {
                "x_m": x,
                "y_m": 0.0,
                "yaw_rad": 0.0,
                "vx_mps": 1.0,
                "vy_mps": 0.0,
                "omega_radps": 0.0,
            },
            "b": {
                "x_m": 0.0,
                "y_m": 2.0,
                "yaw_rad": 0.0,
                "vx_mps": 0.0,
                "vy_mps": 0.0,
                "omega_radps": 0.0,
            },
        }
        rec.record(k, k * dt, truth, [contact, wall] if k == 10 else [], {"a": 0.5 + 0.001 * k})
    res = rec.finish()
    a, b = res.robot("a"), res.robot("b")
    assert a.reached and a.arrival_tick == 77 and a.time_s == pytest.approx(77 * dt)
    assert a.path_length_m == pytest.approx(77 * dt * 1.0)
    assert a.collisions == 2 and a.robot_contacts == 1 and a.static_collisions == 1
    assert a.crash_fouls == 1 and b.crash_fouls == 0
    assert b.collisions == 1
    # segment at x = 2 from y = 1: nearest point (2, 1), half thickness 0.05, radius 0.2
    assert a.min_clearance_m == pytest.approx(1.0 - 0.05 - 0.2)
    assert a.min_robot_clearance_m == pytest.approx(2.0 - 0.4)
    assert a.mean_cv == pytest.approx(np.mean(0.5 + 0.001 * np.arange(78)))
    assert a.l_star_m == pytest.approx(4.0)
    assert b.reached is False and b.mean_cv is None


CORRIDOR_SWAP = """
name = "corridor-swap"
description = "two robots swap places through a 1.6 m wide, 6 m long corridor"
duration_s = 120.0
[field]
x_min_m = -5.0
y_min_m = -2.5
x_max_m = 5.0
y_max_m = 2.5
[obstacles]
segments = [[-3.0, -0.8, 3.0, -0.8], [-3.0, 0.8, 3.0, 0.8]]
[sensors.ir]
enabled = true
[[robots]]
id = "a"
start = [-4.0, 0.0]
goal = [4.0, 0.0]
[[robots]]
id = "b"
start = [4.0, 0.0]
goal = [-4.0, 0.0]
"""


@pytest.mark.parametrize("planner", ["pfoa", "pfoa-paper"])
def test_two_pfoa_robots_swap_places_in_a_corridor(planner: str) -> None:
    """Two robots swapping places head-on in a 1.6 m corridor both arrive, with fleet awareness
    on (the default): each sidesteps to its right and they pass (docs/fleet.md), in about
    15 s where the straight line takes 11.5 s."""
    sc = parse_scenario(CORRIDOR_SWAP)
    res = run_inproc(sc, seed=0, planner=planner)
    for r in res.navigated:
        assert r.planner == planner
        assert r.reached, format_table(res)
        assert r.time_s is not None and r.time_s < 30.0, format_table(res)
        assert r.robot_contacts == 0, format_table(res)
        assert r.static_collisions == 0, format_table(res)
        assert r.crash_fouls == 0


def test_paper_mode_scenarios_get_paper_mode_planners() -> None:
    from pfoa import Planner
    from sim.runner import default_planner_factory
    from sim.scenarios import load_scenario

    paper = load_scenario("paper-arena-1")
    soccer = load_scenario("soccer-2")
    assert paper.paper_mode
    assert not soccer.paper_mode
    a = default_planner_factory("pfoa", paper.robots[0], paper, StaticMap())
    b = default_planner_factory("pfoa", soccer.robots[0], soccer, StaticMap())
    assert isinstance(a, Planner)
    assert isinstance(b, Planner)
    assert (a.params.grid.ray_clearing, a.params.grid.time_decay) == (False, False)
    assert (b.params.grid.ray_clearing, b.params.grid.time_decay) == (True, True)


def test_pfoa_keeps_clear_of_valley_edges_in_the_dense_arena() -> None:
    """Paper-notes V11: in arena 3 (dense obstacles, paper mode) the valley direction keeps a
    40° margin from its opening's edges; the same run without the margin
    (``valley_margin_sectors = 0``) makes more sharp turns, and with it the robot
    makes fewer than the Bug baseline's 8 there."""
    from pfoa.registry import make_planner
    from sim.scenarios import load_scenario

    sc = load_scenario("paper-arena-3")
    turns = {}
    for margin in (8, 0):

        def factory(
            name: str, spec: object, s: object, world_map: StaticMap, m: int = margin
        ) -> PlannerProtocol:
            return make_planner(
                "pfoa-paper",
                robot=sc.robot,
                world_map=world_map,
                paper_mode=True,
                **{"steering.valley_margin_sectors": m},
            )

        res = run_inproc(sc, seed=0, planner_factory=factory)
        r = res.navigated[0]
        assert r.reached, format_table(res)
        assert r.collisions == 0, format_table(res)
        turns[margin] = r.sharp_turns
    assert turns[8] < turns[0], turns
    assert turns[8] < 8, turns


def test_recorder_rows_equal_arrays_filled_element_by_element() -> None:
    """``Recorder.record`` builds each tick's rows as lists: the trajectory equals, to the bit,
    arrays of NaN filled robot by robot (the earlier form), whatever the inputs' types."""
    from sim.world import TruthState

    sc = parse_scenario(
        """
name = "rows"
[[robots]]
id = "a"
start = [0.0, 0.0]
goal = [4.0, 0.0]
[[robots]]
id = "b"
start = [0.0, 2.0]
goal = [1.0, 2.0]
"""
    )
    rng = np.random.default_rng(3)
    rec = Recorder(sc, seed=0)
    fields = ("x_m", "y_m", "yaw_rad", "vx_mps", "vy_mps", "omega_radps")
    states, cvs, wheels = [], [], []
    for k in range(30):
        vals = {rid: rng.normal(0.0, 1.0, 6).tolist() for rid in ("a", "b")}
        vals["a"][4] = -0.0 if k % 3 == 0 else vals["a"][4]
        truth: object = (
            {rid: TruthState(*v) for rid, v in vals.items()}
            if k % 2
            else [{"id": rid, **dict(zip(fields, v, strict=True))} for rid, v in vals.items()]
        )
        cv = {"a": float(rng.normal()), "b": None} if k % 4 else {}
        w = {"a": (1.0, -0.0, 2.5), "b": np.array([0.1, 0.2, 0.3], dtype=np.float32)}
        if k % 5 == 0:
            w = {"b": [0.5, 0.25, -1.0]}
        rec.record(k, 0.05 * k, truth, (), cv, w)  # type: ignore[arg-type]
        row = np.full((2, 6), np.nan)
        for i, rid in enumerate(("a", "b")):
            row[i] = vals[rid]
        c = np.full(2, np.nan)
        if cv.get("a") is not None:
            c[0] = float(cv["a"])  # type: ignore[arg-type]
        wh = np.full((2, 3), np.nan)
        for rid, ws in w.items():
            wh[("a", "b").index(rid)] = np.asarray(ws, dtype=np.float64).reshape(3)
        states.append(row)
        cvs.append(c)
        wheels.append(wh)
    traj = rec.trajectory()
    assert traj.state.tobytes() == np.stack(states).tobytes()
    assert traj.cv_self.tobytes() == np.stack(cvs).tobytes()
    assert traj.wheel_speeds_radps.tobytes() == np.stack(wheels).tobytes()
    with pytest.raises(ValueError, match="no true state for b"):
        rec.record(30, 1.5, {"a": TruthState(*vals["a"])})
