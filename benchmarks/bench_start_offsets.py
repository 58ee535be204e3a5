"""How robust a static-layout result is: each paper arena and Koren–Borenstein layout from its
own start and from five starts offset by 0.10–0.21 m.

Run: ``.venv/bin/python benchmarks/bench_start_offsets.py [--method NAME] [--set K=V ...]
[--scenarios NAME ...] [--jobs N] [--json PATH]``

In paper mode every seed gives the same run, so ``bench paper`` reports one path per layout; a
small change of the planner can flip which way round an obstacle that one path goes.  This runs
every layout from six starts (the scenario's and five offset ones, heading unchanged) and prints,
per layout, the arrivals, runs with a contact, T/T* (mean and max over arrived runs), sharp turns
(mean) and min clearance (min and mean).  ``--set`` overrides a planner parameter (a JSON value),
e.g. ``--set ir_sweep_amplitude_deg=20``, to compare a change against the defaults.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from pfoa.registry import make_planner, planner_names
from sim.bench.paper import PAPER_SCENARIOS
from sim.runner import run_inproc
from sim.scenarios import load_scenario

# (dx, dy) in metres added to the scenario's start; (0, 0) is the scenario itself
START_OFFSETS_M: tuple[tuple[float, float], ...] = (
    (0.0, 0.0),
    (0.1, 0.0),
    (0.0, 0.1),
    (0.15, 0.15),
    (0.05, 0.12),
    (0.12, 0.04),
)


def run_one(task: tuple[str, tuple[float, float], str, dict[str, Any]]) -> dict[str, Any]:
    name, (dx, dy), method, overrides = task
    sc = load_scenario(name)
    first = sc.robots[0]
    x, y, yaw = first.start
    moved = dataclasses.replace(first, start=(x + dx, y + dy, yaw))
    sc = dataclasses.replace(sc, robots=(moved, *sc.robots[1:]))

    def factory(n: str, spec: Any, s: Any, world_map: Any) -> Any:
        return make_planner(
            method, robot=s.robot, world_map=world_map, paper_mode=s.paper_mode, **overrides
        )

    r = run_inproc(sc, planner_factory=factory).navigated[0]
    return {
        "scenario": name,
        "offset_m": [dx, dy],
        "reached": bool(r.reached),
        "t_over_tstar": r.t_over_tstar,
        "sharp_turns": r.sharp_turns,
        "min_clearance_m": r.min_clearance_m,
        "collisions": r.collisions,
    }


def summarise(rows: list[dict[str, Any]], scenarios: list[str]) -> list[dict[str, Any]]:
    out = []
    for name in scenarios:
        rr = [r for r in rows if r["scenario"] == name]
        tt = [r["t_over_tstar"] for r in rr if r["reached"] and r["t_over_tstar"] is not None]
        out.append(
            {
                "scenario": name,
                "runs": len(rr),
                "reached": sum(r["reached"] for r in rr),
                "with_contact": sum(r["collisions"] > 0 for r in rr),
                "t_over_tstar_mean": statistics.fmean(tt) if tt else math.nan,
                "t_over_tstar_max": max(tt) if tt else math.nan,
                "sharp_turns_mean": statistics.fmean(r["sharp_turns"] for r in rr),
                "min_clearance_min_m": min(r["min_clearance_m"] for r in rr),
                "min_clearance_mean_m": statistics.fmean(r["min_clearance_m"] for r in rr),
            }
        )
    return out


def parse_overrides(items: list[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise SystemExit(f"--set wants KEY=VALUE, got {item!r}")
        try:
            out[key] = json.loads(value)
        except json.JSONDecodeError as exc:
            raise SystemExit(f"--set {key}: {value!r} is not a JSON value ({exc})") from None
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--method", choices=planner_names(), default="pfoa")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--scenarios", nargs="+", default=list(PAPER_SCENARIOS))
    ap.add_argument("--jobs", type=int, default=2, choices=(1, 2))
    ap.add_argument("--json", type=Path, help="also write the runs and the summary here")
    args = ap.parse_args(argv)
    overrides = parse_overrides(args.set)
    make_planner(args.method, **overrides)  # a bad name or value fails here, before the runs
    tasks = [(n, o, args.method, overrides) for n in args.scenarios for o in START_OFFSETS_M]
    from tqdm import tqdm

    with ProcessPoolExecutor(args.jobs) as ex:
        rows = list(tqdm(ex.map(run_one, tasks), total=len(tasks), desc="runs", file=sys.stderr))
    summary = summarise(rows, args.scenarios)
    print(f"# {args.method} {json.dumps(overrides)}: {len(START_OFFSETS_M)} starts per layout")
    print(
        f"{'layout':15s} {'reached':>7s} {'contact':>7s} {'T/T* mean':>9s} {'max':>5s} "
        f"{'sharp':>5s} {'clear min':>9s} {'mean':>5s}"
    )
    for s in summary:
        print(
            f"{s['scenario']:15s} {s['reached']:>3d}/{s['runs']:<3d} {s['with_contact']:>7d} "
            f"{s['t_over_tstar_mean']:>9.2f} {s['t_over_tstar_max']:>5.2f} "
            f"{s['sharp_turns_mean']:>5.1f} {s['min_clearance_min_m']:>9.3f} "
            f"{s['min_clearance_mean_m']:>5.3f}"
        )
    fails = sum(s["runs"] - s["reached"] for s in summary)
    contacts = sum(s["with_contact"] for s in summary)
    sharp = sum(r["sharp_turns"] for r in rows)
    print(f"not reached {fails}, runs with a contact {contacts}, sharp turns in all {sharp}")
    if args.json:
        doc = {"method": args.method, "overrides": overrides, "runs": rows, "summary": summary}
        args.json.write_text(json.dumps(doc, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
