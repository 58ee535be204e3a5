"""sim — the pymunk field simulator of pfoa-soccer (no Zenoh here).

The flat nouns are imported lazily (``from sim import World`` loads pymunk only then), so
``import sim.scenario`` stays light and no import cycle can form with the sub-modules.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__all__ = [
    "BodyParams",
    "BounceMover",
    "ContactEvent",
    "FieldSpec",
    "GpsFix",
    "GpsNoise",
    "ImuNoise",
    "ImuReading",
    "IrNoise",
    "MoverSpec",
    "Observation",
    "ObstacleSpec",
    "RandomWalkMover",
    "RayCaster",
    "Recorder",
    "RobotResult",
    "RobotSpec",
    "RunResult",
    "Scenario",
    "ScenarioError",
    "SensorSpec",
    "Trajectory",
    "TruthState",
    "VisibilityGraph",
    "WaypointMover",
    "World",
    "builtin_names",
    "load_scenario",
    "parse_scenario",
    "run_inproc",
]

_WHERE = {
    "BodyParams": "sim.bodies",
    "BounceMover": "sim.movers",
    "ContactEvent": "sim.contacts",
    "FieldSpec": "sim.scenario",
    "GpsFix": "sim.sensors",
    "GpsNoise": "sim.scenario",
    "ImuNoise": "sim.scenario",
    "ImuReading": "sim.sensors",
    "IrNoise": "sim.scenario",
    "MoverSpec": "sim.scenario",
    "Observation": "sim.world",
    "ObstacleSpec": "sim.scenario",
    "RandomWalkMover": "sim.movers",
    "RayCaster": "sim.sensors",
    "Recorder": "sim.recorder",
    "RobotResult": "sim.recorder",
    "RobotSpec": "sim.scenario",
    "RunResult": "sim.recorder",
    "Scenario": "sim.scenario",
    "ScenarioError": "sim.scenarios",
    "SensorSpec": "sim.scenario",
    "Trajectory": "sim.recorder",
    "TruthState": "sim.world",
    "VisibilityGraph": "sim.metrics",
    "WaypointMover": "sim.movers",
    "World": "sim.world",
    "builtin_names": "sim.scenarios",
    "load_scenario": "sim.scenarios",
    "parse_scenario": "sim.scenarios",
    "run_inproc": "sim.runner",
}

if TYPE_CHECKING:
    from sim.bodies import BodyParams
    from sim.contacts import ContactEvent
    from sim.metrics import VisibilityGraph
    from sim.movers import BounceMover, RandomWalkMover, WaypointMover
    from sim.recorder import Recorder, RobotResult, RunResult, Trajectory
    from sim.runner import run_inproc
    from sim.scenario import (
        FieldSpec,
        GpsNoise,
        ImuNoise,
        IrNoise,
        MoverSpec,
        ObstacleSpec,
        RobotSpec,
        Scenario,
        SensorSpec,
    )
    from sim.scenarios import ScenarioError, builtin_names, load_scenario, parse_scenario
    from sim.sensors import GpsFix, ImuReading, RayCaster
    from sim.world import Observation, TruthState, World


def __getattr__(name: str) -> Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'sim' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
