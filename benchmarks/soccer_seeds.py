"""A soccer scene over several world seeds, in process: one table row per seed.

Run:  .venv/bin/python benchmarks/soccer_seeds.py SCENARIO [--seeds 10] [--planner NAME]

For each seed k in 0..``--seeds``−1 runs ``run_inproc(load_scenario(SCENARIO), seed=k)`` (the
scenario's own planners, or every navigated robot on ``--planner``) and prints a Markdown row:
the navigated robots that arrived, their robot contacts, the smallest robot-to-robot clearance
of any navigated robot (true surfaces, metres) and the largest T/T* of an arrived robot, with
the seed's wall time.  This is the traffic check of the navigator in ``soccer-movers`` and
``soccer-22`` (docs/results.md).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from typing import Any

from sim.runner import run_inproc
from sim.scenarios import load_scenario


def seed_row(scenario: str, seed: int, planner: str | None = None) -> str:
    """One seed's Markdown row (see the module's docstring)."""
    t0 = time.monotonic()
    kw: dict[str, Any] = {"planner": planner} if planner is not None else {}
    res = run_inproc(load_scenario(scenario), seed=seed, progress=False, **kw)
    return f"{result_row(seed, res)}  ({time.monotonic() - t0:.0f} s)"


def result_row(seed: int, res: Any) -> str:
    """The row of a seed's run ``res`` (a :class:`sim.recorder.RunResult`), without the time."""
    nav = res.navigated
    arrived = sum(1 for r in nav if r.reached)
    contacts = sum(r.robot_contacts for r in nav)
    gaps = [r.min_robot_clearance_m for r in nav if r.min_robot_clearance_m is not None]
    ratios = [r.t_over_tstar for r in nav if r.t_over_tstar is not None]
    gap = f"{min(gaps):.3f}" if gaps else "-"
    worst = f"{max(ratios):.2f}" if ratios else "-"
    return f"| {seed} | {arrived}/{len(nav)} | {contacts} | {gap} | {worst} |"


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", help="a scenario name or TOML path, e.g. soccer-movers")
    ap.add_argument("--seeds", type=int, default=10, help="seeds 0..N-1 (default 10)")
    ap.add_argument("--planner", default=None, help="every navigated robot on this planner")
    args = ap.parse_args(argv)
    if args.seeds < 1:
        ap.error(f"--seeds must be >= 1, got {args.seeds}")
    print("| seed | arrived | robot contacts (navigated) | min robot clearance m | max T/T* |")
    print("|---|---|---|---|---|")
    for k in range(args.seeds):
        print(seed_row(args.scenario, k, args.planner), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
