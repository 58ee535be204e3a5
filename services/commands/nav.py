"""``pfoa-soccer nav``: navigation services, one instance per robot."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from services.commands.common import DEFAULT_ROUTER, add_zenoh_args, zenoh_endpoints


def register(sub: Any) -> None:
    p = sub.add_parser("nav", help="run navigation for one or more robots")
    add_zenoh_args(p)
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--robot", help="robot id")
    g.add_argument("--robots", help="comma-separated robot ids (one instance each, one process)")
    p.add_argument(
        "--planner", default=None, help="planner name (default: the scenario's, else pfoa)"
    )
    p.add_argument(
        "--goal", default=None, metavar="X,Y", help="fixed goal in metres (one robot only)"
    )
    p.add_argument(
        "--scenario-timeout",
        type=float,
        default=30.0,
        help="wait this long for the sim's scenario (goals, robot params, map); 0: do not wait",
    )
    p.add_argument(
        "--robot-params",
        type=Path,
        default=None,
        metavar="FILE.toml",
        help="the robot's geometry and wheel limits (a [robot] table, as in a scenario); "
        "default: the simulator's scenario, else the default robot",
    )
    p.add_argument(
        "--take-over",
        action="store_true",
        help="start even if another nav already serves one of these robots (stop that one: "
        "two navs would both command the robot)",
    )
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from services.nav import NavConfig, main

    robots = (
        (args.robot,)
        if args.robot
        else tuple(r.strip() for r in args.robots.split(",") if r.strip())
    )
    goal = None
    if args.goal:
        try:
            gx, gy = (float(v) for v in args.goal.split(","))
        except ValueError:
            raise SystemExit(f"--goal must be X,Y in metres, got {args.goal!r}") from None
        goal = (gx, gy)
    robot = None
    if args.robot_params is not None:
        from sim.scenarios import ScenarioError, load_robot_params

        try:
            robot = load_robot_params(args.robot_params)
        except ScenarioError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
    cfg = NavConfig(
        robots=robots,
        field=args.field,
        planner=args.planner,
        zenoh=zenoh_endpoints(args, default_connect=(DEFAULT_ROUTER,)),
        goal=goal,
        scenario_timeout_s=args.scenario_timeout,
        take_over=args.take_over,
        robot=robot,
    )
    return main(cfg)
