"""Planners by name: what the simulator, the services and the command line construct.

Every planner class takes its params dataclass as the first argument (``None`` → defaults) and
the keyword ``world_map`` (a known :class:`~pfoa.geometry.StaticMap`, used only by global
planners such as hybrid A*).  Each params dataclass has a ``robot: RobotParams`` field.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from pfoa.geometry import StaticMap
from pfoa.interface import PlannerProtocol
from pfoa.robot import RobotParams

__all__ = ["make_planner", "planner_names"]

_NAMES = ("pfoa", "apf", "bug", "hybrid-astar", "hybrid-astar-sensed")
# names that never get the known map: hybrid A* planning on its own certainty grid, with only
# the nine IR rays PFOA has (docs/baselines.md, "Map source")
_MAPLESS = frozenset({"hybrid-astar-sensed"})


def planner_names() -> tuple[str, ...]:
    return _NAMES


def _classes(name: str) -> tuple[type[Any], type[Any]]:
    """(planner class, params class) for a name; imported lazily."""
    if name == "pfoa":
        from pfoa.params import PFOAParams
        from pfoa.planner import Planner

        return Planner, PFOAParams
    if name == "apf":
        from pfoa.apf import PotentialFieldParams, PotentialFieldPlanner

        return PotentialFieldPlanner, PotentialFieldParams
    if name == "bug":
        from pfoa.baselines.bug import BugParams, BugPlanner

        return BugPlanner, BugParams
    if name in ("hybrid-astar", "hybrid-astar-sensed"):
        from pfoa.baselines.hybrid_astar import HybridAStarParams, HybridAStarPlanner

        return HybridAStarPlanner, HybridAStarParams
    raise ValueError(f"unknown planner {name!r}; known: {', '.join(_NAMES)}")


def make_planner(
    name: str,
    *,
    robot: RobotParams | None = None,
    world_map: StaticMap | None = None,
    paper_mode: bool = False,
    **overrides: Any,
) -> PlannerProtocol:
    """Construct planner ``name`` with default params, the given robot and any overrides.

    ``paper_mode``: build the params with the class's ``paper_mode()`` constructor where it has
    one (PFOA: the certainty grid only accumulates, as in the paper's static scenes); planners
    without one are unaffected.  ``hybrid-astar-sensed`` is hybrid A* without ``world_map``
    whatever is passed: it plans on what its rays have seen.
    """
    cls, params_cls = _classes(name)
    fields = {f.name for f in dataclasses.fields(params_cls)}
    unknown = set(overrides) - fields
    if unknown:
        raise ValueError(f"planner {name!r} has no parameter(s) {sorted(unknown)}")
    kwargs = dict(overrides)
    if robot is not None:
        kwargs["robot"] = robot
    build = getattr(params_cls, "paper_mode", None) if paper_mode else None
    params = build(**kwargs) if callable(build) else params_cls(**kwargs)
    known = None if name in _MAPLESS else world_map
    planner: PlannerProtocol = cls(params, world_map=known)
    return planner
