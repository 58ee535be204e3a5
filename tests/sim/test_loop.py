"""sim.loop: the order of one tick, arrivals, the end of a run, the in-process command source."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import pytest

from pfoa.command import Command, Diagnostics
from sim.loop import (
    ZERO_WHEELS,
    Frame,
    Observer,
    PlannerSource,
    TickCommands,
    TickLoop,
    n_ticks,
)
from sim.runner import make_planners
from sim.scenario import RobotSpec
from sim.scenarios import parse_scenario
from sim.world import World
from tests.sim.test_runner import OPEN, go_straight


class Log(Observer):
    """Writes down what it is told, as (hook, tick, …)."""

    def __init__(self, events: list[tuple[object, ...]]) -> None:
        self.events = events

    def on_frame(self, frame: Frame) -> None:
        self.events.append(("frame", frame.tick, round(frame.time_s, 9)))

    def on_commands(
        self, frame: Frame, commands: TickCommands, arrived: Mapping[str, float]
    ) -> None:
        self.events.append(("commands", frame.tick, tuple(commands.wheels), dict(arrived)))

    def close(self) -> None:
        self.events.append(("close",))


class Recording:
    """A command source that writes down whom it was asked about, and drives them forward."""

    def __init__(self, events: list[tuple[object, ...]], wheels: tuple[float, float, float]):
        self.events = events
        self.wheels = wheels

    def commands(self, frame: Frame, active: Sequence[RobotSpec]) -> TickCommands:
        self.events.append(("source", frame.tick, tuple(r.id for r in active)))
        return TickCommands(wheels={r.id: self.wheels for r in active})


def _loop(scenario_text: str = OPEN, **kw: object) -> tuple[TickLoop, list[tuple[object, ...]]]:
    sc = parse_scenario(scenario_text)
    world = World(sc, seed=0)
    obs = world.reset(seed=0)
    events: list[tuple[object, ...]] = []
    source = PlannerSource(sc, make_planners(sc, world, planner_factory=go_straight))

    class Spy(Recording):
        def commands(self, frame: Frame, active: Sequence[RobotSpec]) -> TickCommands:
            super().commands(frame, active)
            return source.commands(frame, active)

    return TickLoop(world, obs, Spy(events, ZERO_WHEELS), [Log(events)], **kw), events  # type: ignore[arg-type]


def test_each_tick_reads_then_asks_then_tells_and_arrived_robots_get_zero() -> None:
    loop, events = _loop()
    ran = loop.run()
    assert events[:3] == [
        ("frame", 0, 0.0),
        ("source", 0, ("a", "b")),
        ("commands", 0, ("a", "b"), {}),
    ]
    assert events[-1] == ("close",)
    # b (2.85 m to go) arrives first; from then on only a is asked, b is still commanded (zero)
    t_b = loop.arrived["b"]
    asked = [e for e in events if e[0] == "source"]
    k_b = next(i for i, e in enumerate(asked) if e[2] == ("a",))
    assert asked[k_b - 1][2] == ("a", "b")
    told = [e for e in events if e[0] == "commands"]
    assert all(e[2] == ("a", "b") for e in told)  # every navigated robot, in scenario order
    assert told[k_b][3] == {"b": t_b}
    # the run ends at the tick at which the last robot arrives: no step after it
    assert set(loop.arrived) == {"a", "b"}
    assert ran == len(told) < n_ticks(loop.scenario)
    assert loop.world.tick == ran - 1
    assert told[-1][3]["a"] == pytest.approx(loop.world.time_s)


def test_stop_when_done_false_runs_to_the_time_limit() -> None:
    short = OPEN.replace("duration_s = 30.0", "duration_s = 15.0")
    loop, _ = _loop(short, stop_when_done=False)
    assert loop.run() == n_ticks(loop.scenario) == 300
    assert set(loop.arrived) == {"a", "b"}


def test_should_stop_ends_the_run_at_the_start_of_a_tick() -> None:
    loop, events = _loop()
    loop.should_stop = lambda: loop.world.tick >= 5
    assert loop.run() == 5  # ticks 0..4 asked, told and stepped; tick 5 not begun
    assert loop.world.tick == 5
    assert [e[1] for e in events if e[0] == "commands"] == [0, 1, 2, 3, 4]
    assert [e[1] for e in events if e[0] == "frame"] == [0, 1, 2, 3, 4]
    assert events[-1] == ("close",)


def test_a_failing_planner_names_its_robot_and_tick_and_the_observers_are_closed() -> None:
    sc = parse_scenario(OPEN)
    world = World(sc, seed=0)
    planners = make_planners(sc, world, planner_factory=go_straight)

    class Broken:
        robot = sc.robot

        def step(self, *args: object) -> None:
            raise ValueError("bad ranges")

    planners["b"] = Broken()  # type: ignore[assignment]
    events: list[tuple[object, ...]] = []
    loop = TickLoop(world, world.reset(seed=0), PlannerSource(sc, planners), [Log(events)])
    with pytest.raises(RuntimeError, match=r"open-two: planner of robot 'b' failed at tick 0"):
        loop.run()
    assert events == [("frame", 0, 0.0), ("close",)]


def test_planner_source_keeps_finite_cv_and_the_diagnostics() -> None:
    sc = parse_scenario(OPEN)
    world = World(sc, seed=0)
    obs = world.reset(seed=0)
    planners = make_planners(sc, world, planner_factory=go_straight)
    plain_step = planners["b"].step

    def nan_cv(*args: Any) -> Command:
        cmd = plain_step(*args)
        return dataclasses.replace(cmd, diagnostics=Diagnostics(cv_self=math.nan))

    planners["b"].step = nan_cv  # type: ignore[method-assign]
    src = PlannerSource(sc, planners)
    got = src.commands(Frame(0, 0.0, world.truth(), [], obs), sc.navigated)
    assert set(got.wheels) == set(got.diagnostics) == {"a", "b"}
    assert got.cv_self == {"a": 0.25}  # b's nan is left out
    assert got.wheels["a"] != ZERO_WHEELS and got.wheels["b"] != ZERO_WHEELS


def test_held_after_arrival_every_navigated_robot_is_asked_and_the_run_still_ends() -> None:
    """Outside paper mode (``hold_after_arrival`` on by default) an arrived robot keeps being
    asked for, and its command is applied (not replaced by zero); its arrival stays latched
    and the run ends at the tick at which the last robot arrives, as without the hold (that
    tick asks nobody, as without the hold)."""
    held = OPEN.replace("paper_mode = true", "paper_mode = false")
    loop, events = _loop(held)
    assert loop.hold
    ran = loop.run()
    asked = [e for e in events if e[0] == "source"]
    assert all(e[2] == ("a", "b") for e in asked[:-1])  # b too, after its arrival
    assert asked[-1][2] == ()  # but on the final tick nobody: its commands are never applied
    assert set(loop.arrived) == {"a", "b"} and loop.arrived["b"] < loop.arrived["a"]
    told = [e for e in events if e[0] == "commands"]
    assert all(e[3].get("b") in (None, loop.arrived["b"]) for e in told)  # latched
    assert ran == len(told) < n_ticks(loop.scenario)

    sc = parse_scenario(held)
    applied: list[dict[str, Any]] = []

    class Wheels(Observer):
        def on_commands(
            self, frame: Frame, commands: TickCommands, arrived: Mapping[str, float]
        ) -> None:
            applied.append({"arrived": dict(arrived), **commands.wheels})

    spin = (0.5, 0.5, 0.5)  # a turn on the spot: b stays on its goal
    at_goal = sc.robots[1]
    sc2 = dataclasses.replace(
        sc, robots=(sc.robots[0], dataclasses.replace(at_goal, start=(3.0, 1.5, 0.0)))
    )
    world = World(sc2, seed=0)
    loop2 = TickLoop(world, world.reset(seed=0), Recording([], spin), [Wheels()])
    loop2.should_stop = lambda: world.tick >= 3
    loop2.run()
    assert applied[0]["arrived"] == {"b": 0.0}  # b starts on its goal
    assert all(a["b"] == spin for a in applied)  # held: its command, not zero
