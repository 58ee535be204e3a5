"""The simulation tick loop: one copy, fed by a command source, watched by observers.

Per control tick k, in this order (the in-process runner, the diagnostics trace and the Zenoh
simulator service all run this loop, so the same scenario and seed give the same run whichever
of them drives it):

1. read the world: tick k, its time, the true state of every robot, the contact events of the
   step that led here, and the observation the last step returned (tick 0: ``World.reset``'s);
2. ``on_frame`` of every observer (the simulator service publishes the tick's messages here);
3. mark arrivals: a navigated robot whose true centre is within the scenario's arrival
   tolerance of its goal has arrived from this tick on (its arrival time is the tick's time);
4. ask the command source for the wheel speeds of every navigated robot still under way; an
   arrived robot gets zero wheel speeds — unless the scenario holds arrived robots
   (``Scenario.holds_after_arrival``): then every navigated robot is asked for, the arrived
   ones hold station at their goals (their planners keep giving way to the others) and their
   arrival stays latched; on the final tick (every navigated robot arrived, the run stops at
   step 6) nobody is asked, held or not, so a run whose robots all arrive together (a
   single-robot run) records the same as without the hold;
5. ``on_commands`` of every observer (the recorder, the trace, the progress bar);
6. stop when every navigated robot has arrived (unless told not to; held or not), else step
   the world with the commands (movers are driven by the world itself).

The run lasts at most ``scenario.duration_s`` (``round(duration_s / control_dt_s)`` ticks) and
ends early when ``should_stop()`` turns true at the start of a tick.

The small API::

    loop = TickLoop(world, first_obs, source, observers)   # world already reset
    loop.run()                 # → ticks run; loop.arrived: robot id → arrival time (s)

``CommandSource.commands(frame, active)`` returns a :class:`TickCommands` for the robots in
``active`` (wheel speeds, and CV_self and the planner's diagnostics where it has them).
:class:`PlannerSource` is the in-process source (every navigated robot's planner called
directly); the Zenoh lockstep and realtime sources live in ``services.sim_commands``.
An :class:`Observer` overrides the hooks it needs; :class:`RecorderObserver` feeds a
:class:`sim.recorder.Recorder`, :class:`ProgressObserver` draws a progress bar.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Protocol

from pfoa.peers import step_with_peers
from sim.peers import fleet_peers
from sim.recorder import Recorder, has_arrived
from sim.scenario import RobotSpec, Scenario

if TYPE_CHECKING:
    from pfoa.interface import PlannerProtocol
    from sim.world import Observation, TruthState, World

__all__ = [
    "ZERO_WHEELS",
    "CommandSource",
    "Frame",
    "Observer",
    "PlannerSource",
    "ProgressObserver",
    "RecorderObserver",
    "StopRule",
    "TickCommands",
    "TickLoop",
    "Wheels",
    "n_ticks",
]

Wheels = tuple[float, float, float]
_PHASES = ("read_s", "commands_s", "observe_s", "world_step_s")
ZERO_WHEELS: Wheels = (0.0, 0.0, 0.0)


@dataclasses.dataclass(frozen=True, eq=False)
class Frame:
    """What the loop read from the world at the start of one control tick."""

    tick: int
    time_s: float
    truth: Mapping[str, TruthState]
    contacts: list[dict[str, Any]]  # the contact events of the step that led here, as dicts
    obs: Mapping[str, Observation]  # every robot's observation of this tick


@dataclasses.dataclass
class TickCommands:
    """A command source's answer for one tick (keys: robot ids).

    ``wheels`` holds a command for every robot the source was asked about; ``cv_self`` only
    the finite values it has; ``diagnostics`` the planner's diagnostics (in-process only)."""

    wheels: dict[str, Wheels] = dataclasses.field(default_factory=dict)
    cv_self: dict[str, float] = dataclasses.field(default_factory=dict)
    diagnostics: dict[str, Any] = dataclasses.field(default_factory=dict)


class CommandSource(Protocol):
    def commands(self, frame: Frame, active: Sequence[RobotSpec]) -> TickCommands:
        """Wheel speeds for each robot of ``active`` (navigated, not arrived — or all navigated
        ones when the scenario holds arrived robots) at this tick."""
        ...


class Observer:
    """Hooks of one tick; every default does nothing."""

    def on_frame(self, frame: Frame) -> None:
        """After the world is read, before arrivals are marked and commands asked for."""

    def on_commands(
        self, frame: Frame, commands: TickCommands, arrived: Mapping[str, float]
    ) -> None:
        """After the commands: ``commands.wheels`` holds every navigated robot (arrived ones
        zero unless held), in the scenario's order; ``arrived`` robot id → arrival time."""

    def close(self) -> None:
        """When the loop ends (also when it fails)."""


class StopRule(Observer):
    """An observer that may end a run early: :class:`TickLoop` asks :meth:`should_stop` before
    every tick (after the previous tick's hooks)."""

    def should_stop(self) -> bool:
        return False


def n_ticks(scenario: Scenario) -> int:
    """The most control ticks a run of ``scenario`` lasts."""
    return round(scenario.duration_s / scenario.control_dt_s)


class TickLoop:
    """Step ``world`` (already reset; ``first_obs`` is what the reset returned) tick by tick."""

    def __init__(
        self,
        world: World,
        first_obs: Mapping[str, Observation],
        source: CommandSource,
        observers: Sequence[Observer] = (),
        *,
        stop_when_done: bool = True,
        should_stop: Callable[[], bool] | None = None,
    ) -> None:
        self.world = world
        self.scenario: Scenario = world.scenario
        self.source = source
        self.observers = tuple(observers)
        self.stop_when_done = stop_when_done
        self.should_stop = should_stop
        self.arrived: dict[str, float] = {}
        self.hold = self.scenario.holds_after_arrival
        # wall seconds per phase: read (world + on_frame), commands, observe (on_commands),
        # world_step
        self.times_s: dict[str, float] = dict.fromkeys(_PHASES, 0.0)
        self._obs = first_obs

    def run(self) -> int:
        """Run to the end; return the number of ticks run."""
        ran = 0
        try:
            for _ in range(n_ticks(self.scenario)):
                if self.should_stop is not None and self.should_stop():
                    break
                ran += 1
                if self._tick():
                    break
        finally:
            for o in self.observers:
                o.close()
        return ran

    def _tick(self) -> bool:
        """One control tick; True when the run is over."""
        world, navigated, times = self.world, self.scenario.navigated, self.times_s
        t_a = time.perf_counter()
        frame = Frame(
            tick=world.tick,
            time_s=world.time_s,
            truth=world.truth(),
            contacts=[c.to_dict() for c in world.drain_contacts()],
            obs=self._obs,
        )
        for o in self.observers:
            o.on_frame(frame)
        t_b = time.perf_counter()
        self._mark_arrivals(frame)
        done = bool(self.stop_when_done and navigated and len(self.arrived) == len(navigated))
        # the robots that get zero wheel speeds (and are not asked): the arrived ones, unless
        # held — but on the final tick nobody is asked (its commands are never applied)
        stopped = self.arrived if (not self.hold or done) else {}
        active = [r for r in navigated if r.id not in stopped]
        got = self.source.commands(frame, active)
        got.wheels = {r.id: ZERO_WHEELS if r.id in stopped else got.wheels[r.id] for r in navigated}
        t_c = time.perf_counter()
        for o in self.observers:
            o.on_commands(frame, got, self.arrived)
        t_d = time.perf_counter()
        times["read_s"] += t_b - t_a
        times["commands_s"] += t_c - t_b
        times["observe_s"] += t_d - t_c
        if done:
            return True
        self._obs = world.step(got.wheels)
        times["world_step_s"] += time.perf_counter() - t_d
        return False

    def _mark_arrivals(self, frame: Frame) -> None:
        tol = self.scenario.arrival_tolerance_m
        for r in self.scenario.navigated:
            if r.id not in self.arrived:
                tr = frame.truth[r.id]
                if has_arrived(tr.x_m, tr.y_m, r.goal, tol):
                    self.arrived[r.id] = frame.time_s


class PlannerSource:
    """The in-process command source: each navigated robot's planner, called directly with its
    observation of the tick (IR ranges, pose estimate), its goal and the control period."""

    def __init__(self, scenario: Scenario, planners: Mapping[str, PlannerProtocol]) -> None:
        self.scenario = scenario
        self.planners = planners

    def commands(self, frame: Frame, active: Sequence[RobotSpec]) -> TickCommands:
        out = TickCommands()
        dt = self.scenario.control_dt_s
        # peers (sim.peers): what the Zenoh sim publishes as pose, for planners that take them
        fleet = fleet_peers(
            self.scenario, frame.obs, frame.time_s, {r.id: self.planners[r.id] for r in active}
        )
        for r in active:
            o = frame.obs[r.id]
            pose = (o.pose.x_m, o.pose.y_m, o.pose.yaw_rad)
            assert r.goal is not None  # navigated
            try:
                cmd = step_with_peers(
                    self.planners[r.id], o.ir_ranges_m.tolist(), pose, r.goal, dt, fleet.get(r.id)
                )
            except Exception as exc:
                raise RuntimeError(
                    f"{self.scenario.name}: planner of robot {r.id!r} failed at tick "
                    f"{frame.tick}: {exc}"
                ) from exc
            w0, w1, w2 = (float(v) for v in cmd.wheel_speeds)
            out.wheels[r.id] = (w0, w1, w2)
            out.diagnostics[r.id] = cmd.diagnostics
            cv = float(cmd.diagnostics.cv_self)
            if math.isfinite(cv):
                out.cv_self[r.id] = cv
        return out


class RecorderObserver(Observer):
    """Feeds every tick to a :class:`sim.recorder.Recorder` (what ``results.json`` is made of)."""

    def __init__(self, recorder: Recorder) -> None:
        self.recorder = recorder

    def on_commands(
        self, frame: Frame, commands: TickCommands, arrived: Mapping[str, float]
    ) -> None:
        self.recorder.record(
            frame.tick, frame.time_s, frame.truth, frame.contacts, commands.cv_self, commands.wheels
        )


class ProgressObserver(Observer):
    """A tqdm progress bar over the run's ticks on stderr, shown once a run has lasted 2 s."""

    def __init__(self, total: int, name: str) -> None:
        from tqdm import tqdm  # type: ignore[import-untyped]

        self.bar = tqdm(
            total=total, desc=name, unit="tick", file=sys.stderr, delay=2.0, leave=False
        )

    def on_commands(
        self, frame: Frame, commands: TickCommands, arrived: Mapping[str, float]
    ) -> None:
        self.bar.update(1)

    def close(self) -> None:
        self.bar.close()
