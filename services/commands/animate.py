"""``pfoa-soccer animate RUN_DIR``: the GIF of a finished run, after the fact."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any


def register(sub: Any) -> None:
    p = sub.add_parser(
        "animate",
        help="make RUN_DIR/match.gif from a run folder (results.json + trajectory.npz)",
        description="Animate a finished run (what `pfoa-soccer run` wrote to RUN_DIR): robots "
        "with their ids and headings, trails, goals, contacts and the sim time, as a GIF.",
    )
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR")
    p.add_argument(
        "--scenario",
        default=None,
        metavar="NAME|FILE",
        help="the run's scenario (default: the name in RUN_DIR/results.json)",
    )
    p.add_argument("--out", type=Path, default=None, help="output GIF (default RUN_DIR/match.gif)")
    p.add_argument("--fps", type=int, default=10, help="frames per second (default 10)")
    p.add_argument(
        "--max-frames", type=int, default=300, help="at most this many frames (default 300)"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_animate)


def _animate(args: argparse.Namespace) -> int:
    from sim.plots import animate_match
    from sim.runner import load_results
    from sim.scenarios import ScenarioError, load_scenario

    results = args.run_dir / "results.json"
    if not results.is_file() or not (args.run_dir / "trajectory.npz").is_file():
        print(f"error: {args.run_dir} has no results.json and trajectory.npz", file=sys.stderr)
        return 2
    name = args.scenario or json.loads(results.read_text())["scenario"]
    try:
        scenario = load_scenario(name)
    except ScenarioError as exc:
        print(f"error: {exc} (give the run's scenario with --scenario)", file=sys.stderr)
        return 2
    result = load_results(args.run_dir)
    out = animate_match(
        args.out or args.run_dir / "match.gif",
        scenario,
        result,
        fps=args.fps,
        max_frames=args.max_frames,
        progress=not args.no_progress,
    )
    print(f"animation: {out}")
    return 0
