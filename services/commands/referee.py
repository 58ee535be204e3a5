"""``pfoa-soccer referee``: the referee service (``serve``, default), ``matches``, ``export``."""

from __future__ import annotations

import argparse
import datetime as _dt
import os
import sys
from pathlib import Path
from typing import Any

from services.commands.common import DEFAULT_ROUTER, add_zenoh_args, zenoh_endpoints

DEFAULT_DB = Path(os.environ.get("PFOA_REFEREE_DB", "referee.sqlite"))


def _add_serve_args(p: argparse.ArgumentParser) -> None:
    add_zenoh_args(p)
    p.add_argument(
        "--match-id",
        default=None,
        help="match id (default: <field>-<UTC time>); "
        "pass the same id to resume a match after a restart",
    )
    p.add_argument("--db", type=Path, default=DEFAULT_DB, help=f"SQLite file ({DEFAULT_DB})")
    p.add_argument(
        "--scenario",
        "--goals",
        dest="scenario",
        default=None,
        metavar="NAME|FILE",
        help="take goals, teams and the arrival tolerance from this scenario",
    )
    p.add_argument(
        "--goal",
        action="append",
        default=[],
        metavar="ID=X,Y",
        help="a robot's goal in metres (repeatable; overrides the scenario's)",
    )
    p.add_argument("--tolerance", type=float, default=None, help="arrival tolerance (m)")
    p.add_argument("--max-runtime", type=float, default=None, help="stop after this many seconds")
    p.add_argument("--no-scoreboard", action="store_true", help="print no scoreboard on exit")


def register(sub: Any) -> None:
    p = sub.add_parser("referee", help="score arrivals and collisions (serve, matches, export)")
    _add_serve_args(p)
    p.set_defaults(func=_serve)
    rsub = p.add_subparsers(dest="referee_command", metavar="SUBCOMMAND")
    s = rsub.add_parser("serve", help="run the referee service (the default)")
    _add_serve_args(s)
    s.set_defaults(func=_serve)
    m = rsub.add_parser("matches", help="list the matches in the SQLite file")
    m.add_argument("--db", type=Path, default=DEFAULT_DB)
    m.set_defaults(func=_matches)
    e = rsub.add_parser("export", help="export one match's events (and score) as JSON or CSV")
    e.add_argument("match", help="match id")
    e.add_argument("--db", type=Path, default=DEFAULT_DB)
    e.add_argument("--format", choices=("json", "csv"), default="json")
    e.add_argument("--out", type=Path, default=None, help="write here instead of stdout")
    e.set_defaults(func=_export)


def _parse_goal(text: str) -> tuple[str, tuple[float, float]]:
    try:
        rid, xy = text.split("=", 1)
        x, y = (float(v) for v in xy.split(","))
    except ValueError:
        raise SystemExit(f"--goal {text!r}: expected ID=X,Y") from None
    return rid.strip(), (x, y)


def build_config(args: argparse.Namespace) -> Any:
    """The RefereeConfig the parsed ``serve`` arguments describe."""
    import dataclasses

    from services.referee.rules import RefereeRules
    from services.referee.service import RefereeConfig

    goals: dict[str, tuple[float, float]] = {}
    teams: dict[str, str] = {}
    rules = RefereeRules()
    scenario_name = ""
    if args.scenario:
        from sim.scenarios import load_scenario

        sc = load_scenario(args.scenario)
        scenario_name = sc.name
        for r in sc.robots:
            if r.goal is not None and r.mover is None:
                goals[r.id] = (float(r.goal[0]), float(r.goal[1]))
            if r.team != "none":
                teams[r.id] = r.team
        rules = dataclasses.replace(rules, arrival_tolerance_m=sc.arrival_tolerance_m)
    for g in args.goal:
        rid, xy = _parse_goal(g)
        goals[rid] = xy
    if args.tolerance is not None:
        rules = dataclasses.replace(rules, arrival_tolerance_m=args.tolerance)
    ep = zenoh_endpoints(args, default_connect=(DEFAULT_ROUTER,))
    stamp = _dt.datetime.now(_dt.UTC).strftime("%Y%m%dt%H%M%S")
    return RefereeConfig(
        match_id=args.match_id or f"{args.field}-{stamp}",
        field=args.field,
        db_path=args.db,
        zenoh=ep,
        goals=goals,
        teams=teams,
        scenario=scenario_name,
        rules=rules,
        max_runtime_s=args.max_runtime,
        print_scoreboard=not args.no_scoreboard,
    )


def _serve(args: argparse.Namespace) -> int:
    from services.referee.service import main

    return main(build_config(args))


def _matches(args: argparse.Namespace) -> int:
    from services.referee.store import RefereeStore

    if not args.db.exists():
        print(f"no referee database at {args.db}", file=sys.stderr)
        return 1
    with RefereeStore(args.db) as store:
        rows = store.list_matches()
    print(
        f"{'match_id':<32} {'field':<10} {'scenario':<20} {'events':>7} {'tick':>8}  started (UTC)"
    )
    for m in rows:
        started = _dt.datetime.fromtimestamp(m.started_at, _dt.UTC).strftime("%Y-%m-%d %H:%M:%S")
        print(
            f"{m.match_id:<32} {m.field:<10} {m.scenario:<20} {m.events:>7} {m.truth_tick:>8}"
            f"  {started}"
        )
    return 0


def _export(args: argparse.Namespace) -> int:
    from services.referee.store import RefereeStore, stored_scoreboard

    if not args.db.exists():
        print(f"no referee database at {args.db}", file=sys.stderr)
        return 1
    with RefereeStore(args.db) as store:
        if store.match(args.match) is None:
            print(f"no match {args.match!r} in {args.db}", file=sys.stderr)
            return 1
        if args.format == "json":
            text = store.export_json(args.match, stored_scoreboard(store, args.match).to_dict())
            text += "\n"
        else:
            text = store.export_csv(args.match)
    if args.out:
        args.out.write_text(text, encoding="utf-8")
    else:
        sys.stdout.write(text)
    return 0
