"""Cost of one ``step`` of the PFOA planners next to the plain potential field, in µs.

Run:  .venv/bin/python benchmarks/bench_planner.py [--repeats N]

Inputs are recorded from closed-loop runs in the kinematic sandbox (a multi-wall 10 × 10 m arena
from (0, 0) to (9.5, 9.8), and a U trap), so the planners see realistic ranges, grid contents and
steering modes; then each planner replays its own recorded inputs from a fresh ``reset()``
``--repeats`` times and every ``step`` call is timed with ``time.perf_counter_ns`` (wall) and,
in a second pass, ``time.thread_time_ns`` (this thread's CPU time: less sensitive to other load
on the machine, coarser).  The input validation is part of the measured cost.  Prints median,
p99 and mean wall time, the median and p99 CPU time, and the CPU median as a ratio to the plain
potential field's in the same run (the figure to compare across loaded machines), per planner
and scene, with the load average.  ``pfoa`` is the navigator (the default: the route stage on),
``pfoa-paper`` the paper's method, as in the soccer scenes and in paper mode.

Stages:  .venv/bin/python benchmarks/bench_planner.py --stages [--repeats N] [--wall] prints,
per PFOA planner and scene, each stage's thread CPU time per step (its median call × its calls
per step, over the replays: medians, so that preemption on a loaded machine does not count),
timed with ``time.thread_time_ns`` (``--wall``: ``time.perf_counter_ns``) by wrapping each stage
the step calls (``thread_time_ns`` costs ≈ 0.35 µs a call on the development VM, the wrapper
≈ 1 µs more), the peer stage's methods apart (its ``track`` is the moving-obstacle tracker), and
the rest: the median step before wrapping less those, the step's own code (the wrappers' own
cost falls outside both).

Digest:  .venv/bin/python benchmarks/bench_planner.py --digest 700 prints a SHA-256 of every
command, its diagnostics, the grid, the tracker's discs and the route's progress over 700
closed-loop sandbox steps of each PFOA planner on each scene: a change meant to keep the outputs
bit for bit keeps it (run it before and after, or with ``PYTHONPATH`` to another checkout).

Compare:  .venv/bin/python benchmarks/bench_planner.py --repeats 3 --compare DIR [--compare DIR2]
[--rounds N] runs this tree's benchmark and each other checkout's own ``bench_planner.py`` (with
``PYTHONPATH=DIR``, and DIR/.venv/bin/python when there is one) in fresh processes, one after
the other, ``--rounds`` times, and prints per planner and scene the median over the rounds of
each run's CPU median, its range, its ratio to the plain potential field of the same run and to
each other tree's planner of the same name (or the one ``--as NAME=OTHER`` names, where that
tree has it) in the same round, and the median over the rounds of each run's CPU p99 (range).

In one process:  .venv/bin/python benchmarks/bench_planner.py --inproc DIR [--rounds N] loads
DIR's ``pfoa`` as a second package (a copy under a temporary directory, its imports renamed),
records each PFOA planner's inputs on both scenes with this tree's planner, and replays them on
both trees' planners alternately (the order flipped each round; ``--repeats`` replays a round),
with the plain potential field in the same rounds: per planner and scene the median over the
rounds of each tree's CPU median and p99 and of the per-round ratio this / other (range).  The
same process, the same inputs and interleaved rounds resolve a few per cent that separate
processes on a loaded machine do not.  ``--inproc . --set KEY=VALUE`` (JSON values, dotted keys,
repeatable) replays this tree's planners with the overrides against the same planners without
them: what a change of parameters would cost or save on the same inputs.  ``--interleave``
gives each recorded input to both trees' planners in turn (which goes first alternates step by
step) instead of replaying one tree's run after the other's: a change in the machine's load
within a run then touches both alike.
"""

from __future__ import annotations

import argparse
import gc
import math
import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from pfoa import PFOAParams, Planner, PlannerProtocol, PotentialFieldPlanner
from pfoa.geometry import StaticMap
from pfoa.sandbox import KinematicWorld

ARENA = StaticMap.box(-0.3, -0.3, 10.3, 10.3)
SCENES: dict[str, tuple[StaticMap, tuple[float, float, float], tuple[float, float]]] = {
    "multi-wall": (
        StaticMap.build(
            [
                (2.0, 1.5, 5.0, 1.5),
                (6.0, 3.0, 6.0, 6.5),
                (1.5, 4.0, 4.0, 5.5),
                (7.0, 7.5, 9.0, 7.5),
                (3.0, 8.0, 5.5, 8.0),
                (8.0, 1.0, 8.0, 4.0),
                *ARENA,
            ]
        ),
        (0.0, 0.0, math.pi / 4),
        (9.5, 9.8),
    ),
    "u-trap": (
        StaticMap.build([(4.5, 3.8, 4.5, 6.2), (3.0, 6.2, 4.5, 6.2), (3.0, 3.8, 4.5, 3.8), *ARENA]),
        (0.5, 5.0, 0.0),
        (8.0, 5.0),
    ),
}

Inputs = list[tuple[list[float], tuple[float, float, float], tuple[float, float]]]


def record(planner: PlannerProtocol, scene: str, steps: int = 900) -> Inputs:
    world, start, goal = SCENES[scene]
    sim = KinematicWorld(world, planner.robot, start)
    out: Inputs = []
    for _ in range(steps):
        if math.hypot(sim.pose[0] - goal[0], sim.pose[1] - goal[1]) <= 0.15:
            break
        ranges = sim.ranges().tolist()
        out.append((ranges, sim.pose, goal))
        cmd = planner.step(ranges, sim.pose, goal, 0.05)
        sim.step(cmd.wheel_speeds, 0.05)
    return out


def time_steps(
    planner: PlannerProtocol,
    inputs: Inputs,
    repeats: int,
    clock: Callable[[], int] = time.perf_counter_ns,
) -> np.ndarray:
    samples: list[int] = []
    step = planner.step
    gc.collect()
    gc.disable()
    try:
        for _ in range(repeats):
            planner.reset()
            for ranges, pose, goal in inputs:
                t0 = clock()
                step(ranges, pose, goal, 0.05)
                samples.append(clock() - t0)
    finally:
        gc.enable()
    return np.asarray(samples, dtype=np.float64) / 1000.0


def time_pair(
    planners: tuple[PlannerProtocol, PlannerProtocol],
    inputs: Inputs,
    repeats: int,
    clock: Callable[[], int] = time.thread_time_ns,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`time_steps` for two planners at once, step by step: each input goes to both (which
    goes first alternates step by step), so that the machine's load touches both alike."""
    samples: tuple[list[int], list[int]] = ([], [])
    steps = (planners[0].step, planners[1].step)
    gc.collect()
    gc.disable()
    try:
        for _ in range(repeats):
            for pl in planners:
                pl.reset()
            for k, (ranges, pose, goal) in enumerate(inputs):
                for i in (0, 1) if k % 2 == 0 else (1, 0):
                    t0 = clock()
                    steps[i](ranges, pose, goal, 0.05)
                    samples[i].append(clock() - t0)
    finally:
        gc.enable()
    return (
        np.asarray(samples[0], dtype=np.float64) / 1000.0,
        np.asarray(samples[1], dtype=np.float64) / 1000.0,
    )


Table = dict[tuple[str, str], float]  # (planner, scene) -> CPU median µs (or p99)


def _run_tree(tree: Path, repeats: int) -> tuple[Table, Table]:
    """Run ``tree``'s own bench_planner.py in a fresh process; its CPU medians and p99s by
    row."""
    py = tree / ".venv" / "bin" / "python"
    cmd = [
        str(py if py.exists() else sys.executable),
        str(tree / "benchmarks" / "bench_planner.py"),
    ]
    env = {**os.environ, "PYTHONPATH": str(tree)}
    out = subprocess.run(
        [*cmd, "--repeats", str(repeats)], env=env, check=True, capture_output=True, text=True
    ).stdout
    table: Table = {}
    p99: Table = {}
    for line in out.splitlines():
        if line.startswith(("#", "-", "planner")) or len(line) < 40:
            continue
        name, fields = line[:30].strip(), line[31:].split()
        # scene, steps, median, p99, mean, cpu median, cpu p99
        table[(name, fields[0])] = float(fields[5])
        p99[(name, fields[0])] = float(fields[6])
    return table, p99


def _apf(table: Table, scene: str) -> float:
    return next(v for (n, s), v in table.items() if s == scene and n.startswith("apf"))


def compare(trees: list[Path], rounds: int, repeats: int, aliases: dict[str, str]) -> None:
    """Run each tree's benchmark alternately ``rounds`` times; summarise (see the docstring)."""
    runs: list[list[Table]] = [[] for _ in trees]
    tails: list[list[Table]] = [[] for _ in trees]
    for r in range(rounds):
        for k, tree in enumerate(trees):
            load = os.getloadavg()[0]
            med, p99 = _run_tree(tree, repeats)
            runs[k].append(med)
            tails[k].append(p99)
            print(f"# round {r + 1}: {tree} (load average {load:.2f} before)", flush=True)
    print(
        f"{'tree':<6} {'planner':<30} {'scene':<11} {'cpu median µs (range)':>24} "
        f"{'× apf':>6} "
        + " ".join(f"{'÷ tree ' + str(k):>9}" for k in range(1, len(trees)))
        + f" {'cpu p99 µs (range)':>22}"
    )
    for k, tree_runs in enumerate(runs):
        for key in tree_runs[0]:
            vals = [t[key] for t in tree_runs if key in t]
            ratio = [t[key] / _apf(t, key[1]) for t in tree_runs if key in t]
            rel = []
            for other in runs[1:]:
                okey = (aliases.get(key[0], key[0]), key[1])
                if okey not in other[0]:
                    okey = key
                pairs = [
                    a[key] / b[okey]
                    for a, b in zip(tree_runs, other, strict=True)
                    if key in a and okey in b
                ]
                rel.append(f"{float(np.median(pairs)):>9.2f}" if pairs else f"{'—':>9}")
            rng = f"{np.median(vals):.0f} ({min(vals):.0f}–{max(vals):.0f})"
            tail = [t[key] for t in tails[k] if key in t]
            trng = f"{np.median(tail):.0f} ({min(tail):.0f}–{max(tail):.0f})"
            print(
                f"{k:<6} {key[0]:<30} {key[1]:<11} {rng:>24} {float(np.median(ratio)):>6.2f} "
                + " ".join(rel)
                + f" {trng:>22}"
            )
    for k, tree in enumerate(trees):
        print(f"# tree {k}: {tree}")


def _other_pfoa(tree: Path) -> Any:
    """``tree``'s ``pfoa`` imported as the package ``pfoa_other`` (a renamed copy)."""
    import importlib
    import re
    import shutil
    import tempfile

    root = Path(tempfile.mkdtemp(prefix="bench_planner_"))
    dst = root / "pfoa_other"
    shutil.copytree(tree / "pfoa", dst, ignore=shutil.ignore_patterns("__pycache__"))
    pat = re.compile(r"\bpfoa(?=[. ]|$)", re.MULTILINE)
    for f in dst.rglob("*.py"):
        f.write_text(pat.sub("pfoa_other", f.read_text()))
    sys.path.insert(0, str(root))
    return importlib.import_module("pfoa_other")


def inproc(
    tree: Path,
    rounds: int,
    repeats: int,
    overrides: dict[str, Any] | None = None,
    interleave: bool = False,
) -> None:
    """This tree's and ``tree``'s planners on the same recorded inputs in one process,
    alternately (see the module docstring); ``overrides``: for this tree's planners only;
    ``interleave``: the two planners step by step in turn (:func:`time_pair`), not run by run."""
    here = sys.modules["pfoa"]
    other = here if overrides else _other_pfoa(tree)
    kinds: dict[str, str | None] = {
        "pfoa (the navigator)": "navigator",
        "pfoa-paper": None,
        "pfoa-paper (paper mode)": "paper_mode",
    }

    def make(mod: Any, kind: str | None, ov: dict[str, Any] | None = None) -> Any:
        p = getattr(mod.PFOAParams, kind)() if kind else mod.PFOAParams()
        return mod.Planner(p.replace(**ov) if ov else p)

    inputs = {
        (n, s): record(make(sys.modules["pfoa"], k), s) for n, k in kinds.items() for s in SCENES
    }
    res: dict[tuple[str, str, str], list[tuple[float, float]]] = {}
    loads = []
    for r in range(rounds):
        loads.append(os.getloadavg()[0])
        for (name, scene), inp in inputs.items():
            trees = [("this", here, overrides), ("other", other, None)]
            if interleave:
                pair = (make(here, kinds[name], overrides), make(other, kinds[name]))
                for label, cpu in zip(
                    ("this", "other"), time_pair(pair, inp, repeats), strict=True
                ):
                    res.setdefault((name, scene, label), []).append(
                        (float(np.median(cpu)), float(np.percentile(cpu, 99)))
                    )
                continue
            for label, mod, ov in trees if r % 2 == 0 else trees[::-1]:
                cpu = time_steps(make(mod, kinds[name], ov), inp, repeats, time.thread_time_ns)
                res.setdefault((name, scene, label), []).append(
                    (float(np.median(cpu)), float(np.percentile(cpu, 99)))
                )
        for scene in SCENES:
            cpu = time_steps(
                PotentialFieldPlanner(), inputs[("pfoa-paper", scene)], repeats, time.thread_time_ns
            )
            res.setdefault(("apf (plain potential field)", scene, "this"), []).append(
                (float(np.median(cpu)), float(np.percentile(cpu, 99)))
            )
    against = f"this tree without {overrides}" if overrides else str(tree)
    how = ", step by step in turn" if interleave else ""
    print(
        f"# {rounds} rounds in one process{how} against {against} (load average "
        f"{min(loads):.2f}–{max(loads):.2f})"
    )
    print(
        f"{'planner':<30} {'scene':<11} {'this µs':>8} {'other µs':>9} {'this / other (range)':>22}"
        f" {'p99 this':>9} {'p99 other':>10}"
    )
    for (name, scene, label), runs in res.items():
        if label != "this":
            continue
        med = float(np.median([a for a, _ in runs]))
        tail = float(np.median([b for _, b in runs]))
        if (name, scene, "other") not in res:
            print(f"{name:<30} {scene:<11} {med:>8.1f} {'—':>9} {'—':>22} {tail:>9.0f}")
            continue
        oth = res[(name, scene, "other")]
        ratio = [a[0] / b[0] for a, b in zip(runs, oth, strict=True)]
        rng = f"{np.median(ratio):.3f} ({min(ratio):.2f}–{max(ratio):.2f})"
        print(
            f"{name:<30} {scene:<11} {med:>8.1f} {np.median([a for a, _ in oth]):>9.1f} {rng:>22}"
            f" {tail:>9.0f} {np.median([b for _, b in oth]):>10.0f}"
        )


class _Timed:
    """A stage whose method calls append their time to ``acc[label]`` (ns; ``clock``: thread
    CPU time or wall time); ``per_method``: one label per method (``label: method``)."""

    def __init__(
        self,
        inner: object,
        label: str,
        acc: dict[str, list[int]],
        clock: Callable[[], int] = time.thread_time_ns,
        per_method: bool = False,
    ) -> None:
        self._inner, self._label, self._acc = inner, label, acc
        self._clock, self._per_method = clock, per_method

    def __getattr__(self, name: str) -> object:
        attr = getattr(self._inner, name)
        if not callable(attr):
            return attr
        label = f"{self._label}: {name}" if self._per_method else self._label
        acc, clock = self._acc, self._clock

        def timed(*a: object, **k: object) -> object:
            t0 = clock()
            try:
                return attr(*a, **k)
            finally:
                acc.setdefault(label, []).append(clock() - t0)

        return timed


_STAGE_LABELS = {
    "mapper": "grid update (eq. 10, clearing, decay)",
    "route": "route stage",
    "heading": "heading (eqs. 1-6)",
    "histogram": "histogram (eqs. 11, 12) set-up",
    "attraction": "attraction (eq. 7)",
    "weighting": "risk weighting (eqs. 9, 13, 14)",
    "damping": "damping",
    "modes": "FORCE ⇄ VALLEY (with h' when asked)",
    "path": "path check",
    "steer": "steering direction",
    "lag": "velocity lag",
    "command": "wheel command",
    "peers": "peer stage",
}
# stages whose methods are timed apart (the peer stage's tracker, `track`, is most of it)
_PER_METHOD = {"peers"}


def stages(repeats: int, wall: bool = False) -> None:
    """Each stage's thread CPU time (``wall``: wall time) per step (see the module
    docstring)."""
    import pfoa.planner as planner_module

    makers = {
        "pfoa (the navigator)": PFOAParams.navigator,
        "pfoa-paper": PFOAParams,
        "pfoa-paper (paper mode)": PFOAParams.paper_mode,
    }
    validate = planner_module.validate_step
    for scene in SCENES:
        for name, make in makers.items():
            planner = Planner(make())
            inputs = record(planner, scene)
            clock = time.perf_counter_ns if wall else time.thread_time_ns
            bare = float(np.median(time_steps(planner, inputs, repeats, clock)))  # unwrapped
            acc: dict[str, list[int]] = {}
            s = planner._s
            for attr, label in _STAGE_LABELS.items():
                if getattr(s, attr, None) is not None:
                    stage = _Timed(getattr(s, attr), label, acc, clock, attr in _PER_METHOD)
                    setattr(s, attr, stage)
            s.repulsions = tuple(
                _Timed(t, f"repulsion: {type(t).__name__}", acc, clock)  # type: ignore[misc]
                for t in s.repulsions
            )
            timed_planner: Any = _Timed(planner, "diagnostics", acc, clock)
            planner._diagnostics = timed_planner._diagnostics
            timed_module: Any = _Timed(planner_module, "input checks", acc, clock)
            planner_module.validate_step = timed_module.validate_step
            try:
                total = time_steps(planner, inputs, repeats, clock)
            finally:
                planner_module.validate_step = validate
            n = total.size
            kind = "wall time" if wall else "thread CPU time"
            print(
                f"{name} — {scene}: {n} steps, {kind} per step: median {bare:.1f} µs "
                f"(wrapped: median {np.median(total):.1f} µs, mean {total.mean():.1f} µs)"
            )
            # per stage: the median call × calls per step (medians: robust to preemption)
            cost = {k: float(np.median(v)) / 1000.0 * len(v) / n for k, v in acc.items()}
            for label, us in sorted(cost.items(), key=lambda kv: -kv[1]):
                print(f"  {label:<40} {us:>7.1f} µs")
            rest = bare - sum(cost.values())
            print(f"  {'the rest: the step itself':<40} {rest:>7.1f} µs")


def digest(steps: int) -> None:
    """A SHA-256 of what the PFOA planners do over ``steps`` closed-loop sandbox steps on each
    scene (the multi-wall goal moved half way): every command, its diagnostics (h' every third
    step), the grid's certainty and stamps, the moving-obstacle tracker's discs and the route's
    progress — equal before and after a change that keeps the outputs bit for bit."""
    import hashlib
    import struct

    makers: dict[str, Callable[[], PFOAParams]] = {
        "pfoa (the navigator)": PFOAParams.navigator,
        "pfoa-paper": PFOAParams,
        "pfoa-paper (paper mode)": PFOAParams.paper_mode,
    }
    total = hashlib.sha256()
    for name, make in makers.items():
        for scene, (world, start, goal) in SCENES.items():
            planner = Planner(make())
            sim = KinematicWorld(world, planner.robot, start)
            h = hashlib.sha256()
            for k in range(steps):
                g = goal if k < steps // 2 or scene == "u-trap" else (goal[0] - 3.0, goal[1] - 1.0)
                cmd = planner.step(sim.ranges().tolist(), sim.pose, g, 0.05)
                d = cmd.diagnostics
                h.update(struct.pack("7d", cmd.vx, cmd.vy, cmd.omega, *cmd.wheel_speeds, d.cv_self))
                fields = (d.cv_risk, d.heading_error_rad, d.f_att, d.f_rep, d.f_total, d.mode)
                h.update(repr((*fields, d.sector)).encode())
                if k % 3 == 0:
                    hist = d.histogram
                    assert hist is not None
                    h.update(hist.tobytes())
                h.update(planner.grid.cv.tobytes())
                h.update(planner.grid.stamp.tobytes())
                stage = planner._s.peers
                if stage is not None and stage._movers is not None:
                    h.update(repr(stage._movers.discs(planner.time_s)).encode())
                route = planner.route
                if route is not None:
                    h.update(repr((route.progress_m, route.plan_count, route.route_count)).encode())
                sim.step(cmd.wheel_speeds, 0.05)
            print(f"{name:<30} {scene:<11} {h.hexdigest()[:16]}", flush=True)
            total.update(h.digest())
    print(f"{'all':<42} {total.hexdigest()[:16]}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="replays of each recorded run")
    ap.add_argument(
        "--compare",
        type=Path,
        action="append",
        default=[],
        metavar="DIR",
        help="another checkout whose bench_planner.py runs alternately with this one",
    )
    ap.add_argument(
        "--inproc",
        type=Path,
        default=None,
        metavar="DIR",
        help="another checkout's planners replayed alternately with this tree's, in one process",
    )
    ap.add_argument(
        "--rounds", type=int, default=3, help="with --compare or --inproc: runs of each tree"
    )
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="with --inproc .: this tree's planners with these parameters against without",
    )
    ap.add_argument(
        "--as",
        dest="aliases",
        action="append",
        default=[],
        metavar="NAME=OTHER",
        help="with --compare: this tree's planner NAME against the others' OTHER",
    )
    ap.add_argument(
        "--interleave",
        action="store_true",
        help="with --inproc: the two trees' planners step by step in turn, not run by run",
    )
    ap.add_argument("--stages", action="store_true", help="each stage's CPU time per step")
    ap.add_argument("--wall", action="store_true", help="with --stages: wall time, not CPU")
    ap.add_argument(
        "--digest",
        type=int,
        default=0,
        metavar="STEPS",
        help="print a hash of the planners' outputs over STEPS closed-loop steps a scene",
    )
    args = ap.parse_args()
    if args.digest:
        digest(args.digest)
        return
    if args.stages:
        stages(args.repeats, args.wall)
        return
    if args.inproc is not None:
        from bench_start_offsets import parse_overrides  # benchmarks/ is the script's directory

        inproc(
            args.inproc.resolve(),
            args.rounds,
            args.repeats,
            parse_overrides(args.set),
            args.interleave,
        )
        return
    if args.compare:
        here = Path(__file__).resolve().parent.parent
        aliases = dict(a.split("=", 1) for a in args.aliases)
        compare([here, *args.compare], args.rounds, args.repeats, aliases)
        return
    makers: dict[str, Callable[[], PlannerProtocol]] = {
        "apf (plain potential field)": lambda: PotentialFieldPlanner(),
        "pfoa (the navigator)": lambda: Planner(PFOAParams.navigator()),
        "pfoa-paper": lambda: Planner(PFOAParams()),
        "pfoa-paper (paper mode)": lambda: Planner(PFOAParams.paper_mode()),
    }
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"# Planner.step cost — {platform.python_implementation()} {platform.python_version()}, "
        f"numpy {np.__version__}, {platform.machine()}, {os.cpu_count()} CPUs, "
        f"load average {load:.2f}"
    )
    header = (
        f"{'planner':<30} {'scene':<11} {'steps':>6} {'median µs':>10} {'p99 µs':>9} "
        f"{'mean µs':>9} {'cpu median µs':>14} {'cpu p99 µs':>11} {'cpu / apf':>10}"
    )
    print(header)
    print("-" * len(header))
    for scene in SCENES:
        base = math.nan
        for name, make in makers.items():
            planner = make()
            inputs = record(planner, scene)
            for _ in range(2):  # warm-up
                time_steps(planner, inputs[:50], 1)
            us = time_steps(planner, inputs, args.repeats)
            cpu = time_steps(planner, inputs, args.repeats, time.thread_time_ns)
            med = float(np.median(cpu))
            base = med if math.isnan(base) else base  # the plain potential field comes first
            print(
                f"{name:<30} {scene:<11} {us.size:>6} {np.median(us):>10.1f} "
                f"{np.percentile(us, 99):>9.1f} {us.mean():>9.1f} {med:>14.1f} "
                f"{np.percentile(cpu, 99):>11.1f} {med / base:>10.2f}"
            )


if __name__ == "__main__":
    main()
