"""``pfoa-soccer bench``: the paper's evaluation and the dynamic-obstacle benchmark, in-process.

``bench paper --out DIR`` runs every method on the paper arenas and the Koren–Borenstein layouts
(lockstep, fixed seeds 0..N−1) and writes ``DIR/table.md``, ``DIR/table.json`` and the figures;
``bench dynamic --out DIR`` runs the soccer-field scenes with K scripted movers and writes
``DIR/episodes.jsonl`` (one line per episode, as they finish), ``DIR/table.md``,
``DIR/table.json`` and ``DIR/success_vs_k.png``; ``bench generalize`` (in
``services.commands.bench_generalize``) runs every method on generated layouts.  See
``sim.bench`` and docs/results.md.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ["add_common_options", "register"]


def _csv(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def _ints(text: str) -> list[int]:
    try:
        out = [int(t) for t in _csv(text)]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated integers, got {text!r}"
        ) from None
    if not out or any(k < 0 for k in out):
        raise argparse.ArgumentTypeError(f"expected integers >= 0, got {text!r}")
    return out


def _positive(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {v}")
    return v


def register(sub: Any) -> None:
    p = sub.add_parser(
        "bench",
        help="the paper's evaluation (Table 2, figures) and the dynamic-obstacle benchmark",
        description="Benchmarks run in this process, lockstep, with fixed seeds.",
    )
    bsub = p.add_subparsers(dest="bench", metavar="BENCH")
    _register_paper(bsub)
    _register_dynamic(bsub)
    from services.commands.bench_generalize import register_generalize
    from services.commands.bench_swap import register_swap

    register_generalize(bsub)
    register_swap(bsub, add_common_options, _ints, _positive)

    def _help(args: argparse.Namespace) -> int:
        p.print_help()
        return 2

    p.set_defaults(func=_help)


def add_common_options(q: argparse.ArgumentParser, methods: Sequence[str]) -> None:
    """The options every bench takes: ``--out``, ``--methods``, ``--jobs``, ``--no-progress``."""
    from pfoa.registry import planner_names

    q.add_argument("--out", type=Path, required=True, metavar="DIR")
    q.add_argument(
        "--methods",
        nargs="+",
        choices=planner_names(),
        default=list(methods),
        help=f"default: {' '.join(methods)}",
    )
    q.add_argument("--jobs", type=_positive, default=2, help="worker processes, at most 2")
    q.add_argument("--no-progress", action="store_true", help="no progress bar")


def _register_paper(bsub: Any) -> None:
    from sim.bench.paper import PAPER_METHODS, PAPER_SCENARIOS

    pp = bsub.add_parser(
        "paper",
        help="every method on the paper arenas and the Koren–Borenstein layouts",
        description="Writes DIR/table.md, DIR/table.json (mean ± sd over seeds, the paper's "
        "Table 2 beside ours) and the figures (PNG).",
    )
    add_common_options(pp, PAPER_METHODS)
    pp.add_argument("--seeds", type=_positive, default=5, help="seeds 0..N-1 (default 5)")
    pp.add_argument(
        "--scenarios",
        nargs="+",
        default=list(PAPER_SCENARIOS),
        metavar="NAME|FILE",
        help=f"default: {' '.join(PAPER_SCENARIOS)}",
    )
    pp.add_argument(
        "--noise",
        action="store_true",
        help="sensor noise and the Kalman pose on (the paper arenas are noise-free by default, "
        "so every seed gives the same run)",
    )
    pp.add_argument("--no-figures", action="store_true", help="tables only")
    pp.set_defaults(func=_paper)


def _register_dynamic(bsub: Any) -> None:
    from sim.bench.dynamic import DYN_DURATION_S, DYN_MOVERS, DYN_NAVIGATED, DYNAMIC_METHODS

    dp = bsub.add_parser(
        "dynamic",
        help="soccer-field scenes with K scripted movers",
        description="Writes DIR/episodes.jsonl, DIR/table.md, DIR/table.json and "
        "DIR/success_vs_k.png. Episodes run episode-major (every K and method of episode e "
        "before episode e+1), so a partial run is balanced.",
    )
    add_common_options(dp, DYNAMIC_METHODS)
    dp.add_argument(
        "--episodes", type=_positive, default=100, help="episodes per K and method (default 100)"
    )
    dp.add_argument(
        "--movers",
        type=_ints,
        default=list(DYN_MOVERS),
        metavar="K,K,...",
        help="numbers of movers (default " + ",".join(map(str, DYN_MOVERS)) + ")",
    )
    dp.add_argument(
        "--navigated",
        type=_positive,
        default=DYN_NAVIGATED,
        help=f"navigated robots per scene (default {DYN_NAVIGATED})",
    )
    dp.add_argument(
        "--time-limit",
        type=float,
        default=DYN_DURATION_S,
        metavar="S",
        help=f"episode time limit in sim seconds (default {DYN_DURATION_S:g})",
    )
    dp.add_argument(
        "--fleet",
        choices=("on", "off"),
        default=None,
        help="fleet awareness of the planners that take peers (default: as the registry builds "
        "them, on outside paper mode); IR-only methods are unaffected",
    )
    dp.add_argument(
        "--resume",
        action="store_true",
        help="keep the episodes already in DIR/episodes.jsonl and run only the missing ones",
    )
    dp.add_argument(
        "--table-only",
        action="store_true",
        help="run nothing: rebuild the table and plot from DIR/episodes.jsonl",
    )
    dp.set_defaults(func=_dynamic)


def _meta(extra: dict[str, Any]) -> dict[str, Any]:
    from sim.bench.tables import git_commit

    argv = ["pfoa-soccer", *sys.argv[1:]] if sys.argv[0].endswith("pfoa-soccer") else None
    meta: dict[str, Any] = {"commit": git_commit()}
    if argv:
        meta["command"] = shlex.join(argv)
    meta["date_utc"] = time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime())
    meta.update(extra)
    return meta


# ----------------------------------------------------------------------------------- paper


def _paper(args: argparse.Namespace) -> int:
    from sim.bench.paper import PaperTask, paper_scenario, run_paper_task, write_paper_table
    from sim.bench.pool import run_tasks
    from sim.scenarios import ScenarioError

    try:
        scenarios = {name: paper_scenario(name, noise=args.noise) for name in args.scenarios}
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    seeds = list(range(args.seeds))
    tasks = [
        PaperTask(name, meth, seed, noise=args.noise, keep_trajectory=seed == seeds[0])
        for seed in seeds
        for name in args.scenarios
        for meth in args.methods
    ]
    t0 = time.perf_counter()
    results = run_tasks(
        run_paper_task,
        tasks,
        jobs=args.jobs,
        progress=not args.no_progress,
        desc="bench paper",
    )
    wall = time.perf_counter() - t0
    order = {t: i for i, t in enumerate(tasks)}
    results.sort(key=lambda r: order[r[0]])
    records = [rec for _, rec, _, _ in results]
    paths = {(t.scenario, t.method): xy for t, _, xy, _ in results if xy is not None}
    meta = _meta(
        {
            "seeds": f"0..{args.seeds - 1}",
            "noise": args.noise,
            "mode": "noisy: IR noise, GPS/IMU through the Kalman filter"
            if args.noise
            else "as each scenario file says (paper arenas and KB layouts: paper mode, noise "
            "off, true pose: every seed gives the same run, sd = 0)",
            "episodes": len(tasks),
            "wall_s": round(wall, 1),
            "jobs": args.jobs,
        }
    )
    md, js = write_paper_table(args.out, records, meta=meta)
    print(md.read_text())
    if not args.no_figures:
        figs = _paper_figures(args.out, scenarios, paths, args.methods, noise=args.noise)
        for f in figs:
            print(f"figure: {f}")
    print(f"table: {md}\njson: {js}\n{len(tasks)} episodes in {wall:.1f} s")
    return 0


def _paper_figures(
    out: Path,
    scenarios: dict[str, Any],
    paths: dict[tuple[str, str], Any],
    methods: list[str],
    *,
    noise: bool,
) -> list[Path]:
    from sim import plots
    from sim.bench.paper import PAPER_ARENAS
    from sim.bench.traces import trace_run

    figs: list[Path] = []
    arenas = [scenarios[n] for n in scenarios if n in PAPER_ARENAS]
    others = [scenarios[n] for n in scenarios if n not in PAPER_ARENAS]
    names = {"pfoa-paper": "fig6", "hybrid-astar": "fig10", "bug": "fig11"}
    if arenas:
        for meth in methods:
            stem = f"{names[meth]}_" if meth in names else ""
            figs.append(
                plots.plot_trajectories(
                    out / f"{stem}{meth.replace('-', '_')}_trajectories.png",
                    meth,
                    arenas,
                    {sc.name: paths.get((sc.name, meth)) for sc in arenas},
                )
            )
    if others:
        figs.append(
            plots.plot_overlay(
                out / "kb_trajectories.png",
                others,
                paths,
                methods,
                title="Koren–Borenstein layouts (seed 0)",
            )
        )
    if "pfoa-paper" in methods:  # the paper's figures 7-9, of the paper's method
        traced = arenas or list(scenarios.values())[:3]
        traces = [trace_run(sc, "pfoa-paper", seed=0) for sc in traced]
        figs.append(plots.plot_heading_error(out / "fig7_heading_error.png", traces))
        figs.append(plots.plot_forces(out / "fig8_forces.png", traces))
        figs.append(plots.plot_cv_histograms(out / "fig9_cv_histograms.png", traces))
    return figs


# --------------------------------------------------------------------------------- dynamic


def _dynamic(args: argparse.Namespace) -> int:
    from sim import plots
    from sim.bench.dynamic import DYN_DURATION_S, dynamic_rows, write_dynamic_table
    from sim.bench.pool import read_jsonl

    if not args.time_limit > 0.0:
        print("error: --time-limit must be > 0", file=sys.stderr)
        return 2
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    jsonl = out / "episodes.jsonl"
    wall = 0.0
    if args.table_only:
        keep = read_jsonl(jsonl)
        if not keep:
            print(f"error: no episodes in {jsonl}", file=sys.stderr)
            return 2
    else:
        keep, wall = _run_dynamic(args, jsonl)
    key = {m: i for i, m in enumerate(args.methods)}
    keep.sort(key=lambda r: (key.get(r["method"], 99), r["k_movers"], r["episode"]))
    counts: dict[tuple[str, int], int] = {}
    for r in keep:
        counts[(r["method"], r["k_movers"])] = counts.get((r["method"], r["k_movers"]), 0) + 1
    meta = _meta(
        {
            "episodes_per_cell": f"{min(counts.values())}..{max(counts.values())}",
            "navigated_per_scene": args.navigated,
            "time_limit_s": sorted({float(r.get("time_limit_s", DYN_DURATION_S)) for r in keep}),
            "episodes_total": len(keep),
            "wall_s_this_call": round(wall, 1),
            "jobs": args.jobs,
            "fleet": args.fleet or "default",
        }
    )
    md, js = write_dynamic_table(out, keep, meta=meta)
    fig = plots.plot_success_vs_k(out / "success_vs_k.png", dynamic_rows(keep))
    print(md.read_text())
    print(f"table: {md}\njson: {js}\nfigure: {fig}")
    return 0


def _run_dynamic(args: argparse.Namespace, jsonl: Path) -> tuple[list[dict[str, Any]], float]:
    """Run the episodes (``--resume``: those not yet in ``jsonl``); every record, wall s."""
    from sim.bench.dynamic import DynamicTask, run_dynamic_task
    from sim.bench.pool import read_jsonl, run_tasks_to_jsonl

    tasks = [
        DynamicTask(
            k, meth, e, n_navigated=args.navigated, duration_s=args.time_limit, fleet=args.fleet
        )
        for e in range(args.episodes)
        for k in args.movers
        for meth in args.methods
    ]
    keep: list[dict[str, Any]] = []
    if args.resume:
        wanted = {t.key for t in tasks}
        keep = [
            r
            for r in read_jsonl(jsonl)
            if (int(r["k_movers"]), str(r["method"]), int(r["episode"])) in wanted
            and int(r.get("n_navigated", args.navigated)) == args.navigated
            and float(r.get("time_limit_s", args.time_limit)) == args.time_limit
        ]
        done = {(int(r["k_movers"]), str(r["method"]), int(r["episode"])) for r in keep}
        tasks = [t for t in tasks if t.key not in done]
    t0 = time.perf_counter()
    new = run_tasks_to_jsonl(
        run_dynamic_task,
        tasks,
        jsonl,
        keep=keep,
        jobs=args.jobs,
        progress=not args.no_progress,
        desc="bench dynamic",
    )
    wall = time.perf_counter() - t0
    print(f"{len(new)} episodes in {wall:.1f} s", file=sys.stderr)
    return keep + new, wall
