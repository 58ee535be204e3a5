"""``pfoa-soccer run``: run a scenario (over Zenoh by default, or in-process), print the
per-robot table and write ``DIR/results.json``, ``DIR/trajectory.npz`` and ``DIR/match.png``."""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
from collections.abc import Iterator
from pathlib import Path
from types import FrameType
from typing import Any

__all__ = ["DEFAULT_SCENARIO", "register"]

DEFAULT_SCENARIO = "soccer-movers"


def register(sub: Any) -> None:
    from pfoa.registry import planner_names
    from services.secure import DEFAULT_DIR as DEFAULT_SECURE_DIR

    p = sub.add_parser(
        "run",
        help="run a scenario and write results.json (default: the soccer match over Zenoh)",
        description="Run a scenario: with --transport zenoh (the default) as separate services "
        "over a Zenoh router in lockstep, with --transport inproc in this process with each "
        "planner called directly. Both print the per-robot table and write the same "
        "DIR/results.json for the same scenario and seed.",
    )
    p.add_argument(
        "--transport",
        choices=("zenoh", "inproc"),
        default="zenoh",
        help="zenoh: services over a Zenoh router (default); inproc: in this process",
    )
    p.add_argument(
        "--scenario",
        default=DEFAULT_SCENARIO,
        metavar="NAME|FILE",
        help=f"built-in scenario name or TOML file (default {DEFAULT_SCENARIO}; "
        "see `pfoa-soccer scenarios`)",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        metavar="DIR",
        help="output directory (default runs/<scenario>-s<seed>)",
    )
    p.add_argument(
        "--planner",
        choices=planner_names(),
        default=None,
        help="override every navigated robot's planner",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--animate",
        action="store_true",
        help="also write DIR/match.gif, the run as an animation (≤ 300 frames at 10 fps; "
        "takes ~20 s for the default match)",
    )
    p.add_argument(
        "--view",
        nargs="?",
        const="127.0.0.1:8080",
        default=None,
        metavar="HOST:PORT",
        help="zenoh transport only: serve the field console during the match (default "
        "127.0.0.1:8080; open the printed address in a browser; docs/viewer.md)",
    )
    p.add_argument(
        "--record",
        action="store_true",
        help="zenoh transport only: also record the match to DIR/match.mcap "
        "(`pfoa-soccer replay`, `pfoa-soccer view --open`)",
    )
    p.add_argument(
        "--secure",
        nargs="?",
        type=Path,
        const=DEFAULT_SECURE_DIR,
        default=None,
        metavar="DIR",
        help="zenoh transport only: run in the secure profile (TLS router, mTLS + password per "
        "principal, default-deny ACL) with the credentials in DIR (default "
        "deploy/secure/generated in the checkout; created or extended for the scenario's robots; "
        "docs/security.md)",
    )
    p.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from sim.scenarios import ScenarioError, load_scenario

    try:
        scenario = load_scenario(args.scenario)
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    out_dir: Path = args.out or default_out_dir(scenario.name, args.planner, args.seed)
    progress = not args.no_progress
    if args.transport == "inproc" and args.secure is not None:
        print("error: --secure needs --transport zenoh", file=sys.stderr)
        return 2
    if args.transport == "inproc" and (args.record or args.view):
        print("error: --record and --view need --transport zenoh", file=sys.stderr)
        return 2
    try:
        with _claim(out_dir):
            return _run_in(args, scenario, out_dir, progress)
    except _OutDirError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


#: What a run writes in its folder (removed before a new run there, so nothing stale remains).
ARTEFACTS = ("results.json", "trajectory.npz", "match.png", "match.gif", "match.mcap", "score.json",
             "sim_stats.json")  # fmt: skip
_LOCK = ".run.pid"


class _OutDirError(Exception):
    """The output folder cannot be used; the message is one line."""


def default_out_dir(scenario: str, planner: str | None, seed: int) -> Path:
    """``runs/<scenario>[-<planner>]-s<seed>``: runs of other planners do not overwrite it."""
    return Path("runs") / (f"{scenario}-{planner}-s{seed}" if planner else f"{scenario}-s{seed}")


@contextlib.contextmanager
def _claim(out_dir: Path) -> Iterator[None]:
    """Own ``out_dir`` for this run: refuse a file, or a folder another live run is writing
    (its pid in ``.run.pid``); remove an earlier run's artefacts; release at the end."""
    import os

    if out_dir.exists() and not out_dir.is_dir():
        raise _OutDirError(f"--out {out_dir} is a file, not a folder")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _OutDirError(f"cannot create {out_dir}: {exc.strerror}") from None
    lock = out_dir / _LOCK
    try:
        other = int(lock.read_text().strip())
    except (OSError, ValueError):
        other = None
    if other is not None and other != os.getpid() and _pid_alive(other):
        raise _OutDirError(
            f"{out_dir} is being written by another run (pid {other}); choose another --out"
        )
    lock.write_text(f"{os.getpid()}\n")
    for name in ARTEFACTS:
        (out_dir / name).unlink(missing_ok=True)
    try:
        yield
    finally:
        lock.unlink(missing_ok=True)


def _pid_alive(pid: int) -> bool:
    import os

    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _run_in(args: argparse.Namespace, scenario: Any, out_dir: Path, progress: bool) -> int:
    from sim.runner import format_table, write_results

    if args.transport == "inproc":
        from sim.runner import run_inproc

        result = run_inproc(scenario, seed=args.seed, planner=args.planner, progress=progress)
    else:
        try:
            from services.match import run_match
        except ModuleNotFoundError as exc:
            if exc.name not in ("services.match", "zenoh"):
                raise
            print(
                f"error: the Zenoh transport is not available ({exc}); use --transport inproc",
                file=sys.stderr,
            )
            return 2
        try:
            with _signals_interrupt():
                result = run_match(
                    scenario,
                    seed=args.seed,
                    planner=args.planner,
                    out_dir=out_dir,
                    progress=progress,
                    scenario_ref=str(args.scenario),
                    **({"secure": args.secure} if args.secure is not None else {}),
                    **({"record": out_dir / "match.mcap"} if args.record else {}),
                    **({"view": args.view} if args.view else {}),
                )
        except RuntimeError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 1
        except KeyboardInterrupt:  # the services are stopped (run_match's cleanup) by now
            print(f"interrupted: partial results in {out_dir}", file=sys.stderr)
            return 130
    path = write_results(result, out_dir)
    print(format_table(result))
    picture = _plot(scenario, result, out_dir)
    movie = _animate(scenario, result, out_dir, progress) if args.animate else None
    score = out_dir / "score.json"
    if args.transport == "zenoh" and score.is_file():
        import json

        from services.referee.rules import format_score_reply

        print()
        print(format_score_reply(json.loads(score.read_text())))
    print(f"results: {path}")
    if picture is not None:
        print(f"picture: {picture}")
    if movie is not None:
        print(f"animation: {movie}")
    if args.record:
        print(f"recording: {out_dir / 'match.mcap'}")
    return 0


@contextlib.contextmanager
def _signals_interrupt() -> Iterator[None]:
    """SIGTERM and SIGHUP end the run as Ctrl-C does: the services it started are stopped
    before it exits (a SIGKILL they survive only until the kernel tells them: each service ends
    with its parent, services.lifecycle.die_with_parent)."""

    def on_signal(signum: int, frame: FrameType | None) -> None:
        raise KeyboardInterrupt

    old = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGTERM, signal.SIGHUP)}
    try:
        yield
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)


def _plot(scenario: Any, result: Any, out_dir: Path) -> Path | None:
    """DIR/match.png: every robot's path on the field (sim.plots.plot_match)."""
    if result.trajectory is None:
        return None
    from sim.plots import plot_match

    return plot_match(out_dir / "match.png", scenario, result)


def _animate(scenario: Any, result: Any, out_dir: Path, progress: bool) -> Path | None:
    """DIR/match.gif (sim.plots.animate_match)."""
    if result.trajectory is None:
        return None
    from sim.plots import animate_match

    return animate_match(out_dir / "match.gif", scenario, result, progress=progress)
