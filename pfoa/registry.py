"""Planners by name: what the simulator, the services and the command line construct.

Every planner class takes its params dataclass as the first argument (``None`` → defaults) and
the keyword ``world_map`` (a known :class:`~pfoa.geometry.StaticMap`, used only by global
planners such as hybrid A*).  Each params dataclass has a ``robot: RobotParams`` field.
"""

from __future__ import annotations

from typing import Any

from pfoa.geometry import StaticMap
from pfoa.interface import PlannerProtocol
from pfoa.params import with_overrides
from pfoa.robot import RobotParams

__all__ = ["make_planner", "planner_names"]

_NAMES = ("pfoa", "pfoa-paper", "pfoa-route", "apf", "bug", "hybrid-astar", "hybrid-astar-sensed")
# names that never get the known map: hybrid A* planning on its own certainty grid, with only
# the nine IR rays PFOA has (docs/baselines.md, "Map source")
_MAPLESS = frozenset({"hybrid-astar-sensed"})


def planner_names() -> tuple[str, ...]:
    return _NAMES


def _params(cls: type[Any], paper_mode: bool) -> Any:
    """A params class's defaults, or its ``paper_mode()`` variant where it has one."""
    build = getattr(cls, "paper_mode", None) if paper_mode else None
    return build() if callable(build) else cls()


def _build(name: str, paper_mode: bool) -> tuple[type[Any], Any]:
    """(planner class, default params) for a name; imported lazily."""
    if name in ("pfoa", "pfoa-paper", "pfoa-route"):
        from pfoa.params import PFOAParams
        from pfoa.planner import Planner

        if name == "pfoa-paper":  # the paper's method as published
            return Planner, _params(PFOAParams, paper_mode)
        # pfoa (and its alias pfoa-route): the navigator, the route stage above PFOA
        return Planner, PFOAParams.navigator(paper_grid=paper_mode)
    if name == "apf":
        from pfoa.apf import PotentialFieldParams, PotentialFieldPlanner

        return PotentialFieldPlanner, _params(PotentialFieldParams, paper_mode)
    if name == "bug":
        from pfoa.baselines.bug import BugParams, BugPlanner

        return BugPlanner, _params(BugParams, paper_mode)
    if name in ("hybrid-astar", "hybrid-astar-sensed"):
        from pfoa.baselines.hybrid_astar import HybridAStarParams, HybridAStarPlanner

        return HybridAStarPlanner, _params(HybridAStarParams, paper_mode)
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

    ``overrides``: parameter names, or dotted keys into parameter groups
    (``make_planner("pfoa", **{"forces.d0_m": 1.2})``); an unknown one is a ``ValueError``.

    ``paper_mode``: build the params with the class's ``paper_mode()`` constructor where it has
    one (PFOA: the certainty grid only accumulates, as in the paper's static scenes); planners
    without one are unaffected.  ``pfoa`` (the default) is the navigator — the paper's
    equations as the local layer under a route on the robot's own grid
    (:meth:`~pfoa.params.PFOAParams.navigator`); ``pfoa-route`` is another name for it;
    ``pfoa-paper`` is the paper's method as published (``PFOAParams()``).
    ``hybrid-astar-sensed`` is hybrid A* without ``world_map`` whatever is passed: it plans on
    what its rays have seen.
    """
    cls, params = _build(name, paper_mode)
    changes: dict[str, Any] = dict(overrides)
    if robot is not None:
        changes["robot"] = robot
    try:
        params = with_overrides(params, changes)
    except ValueError as exc:
        raise ValueError(f"planner {name!r}: {exc}") from None
    known = None if name in _MAPLESS else world_map
    planner: PlannerProtocol = cls(params, world_map=known)
    return planner
