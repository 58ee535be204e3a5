"""Zenoh transport benchmark: sensor → command latency beside a bare ping-pong, and lockstep speed.

    .venv/bin/python benchmarks/bench_zenoh.py [--n 2000] [--skip-rtf] [--out FILE.json]

Everything runs on loopback through a router process (zenoh-python, mode router):

- bare: this process puts 64 B on ``bench/ping``; an echo process puts it back on ``bench/pong``.
- pipeline: this process plays the simulator for one robot — it puts tick k's ``ir`` and ``pose``
  (msgpack, validated) — and waits for the nav service process's tick-k ``cmd/wheels``.
- planner: ``pfoa.Planner.step`` in this process on the same inputs.

Target: pipeline p99 ≤ 2 × (bare p99 + planner p99).

Then lockstep real-time factors of full matches (router, the match runner's nav processes: one
per core, at most 6, or ``--nav-processes N``; sim):
6 navigated robots at 20 Hz, and 22 robots at a 50 Hz control rate (target ≥ 20× and ≥ 1×),
with each service's CPU seconds per simulated second over the sim's loop (from ``/proc``; on a
shared machine steadier than the real-time factor).  One match alone, about a minute:

    .venv/bin/python benchmarks/bench_zenoh.py --skip-latency --only soccer-22 --no-inproc \
        --duration 10 [--nav-processes N]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import zenoh

import schemas
from pfoa import make_planner
from schemas import keys
from services.procs import ServiceProcess, free_port, wait_port
from services.transport import ZenohEndpoints, make_config

ENC = zenoh.Encoding("application/msgpack")


def _echo(endpoint: str) -> int:
    conf = make_config(ZenohEndpoints(mode="peer", connect=(endpoint,)))
    with zenoh.open(conf) as s:
        pub = s.declare_publisher("bench/pong", congestion_control=zenoh.CongestionControl.BLOCK)
        s.declare_subscriber("bench/ping", lambda smp: pub.put(smp.payload))
        token = s.liveliness().declare_token("bench/alive/echo")
        print("echo ready", flush=True)
        try:
            sys.stdin.read()  # until the parent closes our stdin or kills us
        finally:
            token.undeclare()
    return 0


def _stats_us(samples_s: list[float]) -> dict[str, float]:
    a = np.asarray(samples_s) * 1e6
    return {
        "n": int(a.size),
        "median_us": float(np.median(a)),
        "p99_us": float(np.percentile(a, 99)),
        "mean_us": float(a.mean()),
    }


def _wait_alive(s: zenoh.Session, key: str, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if any(r.ok is not None for r in s.liveliness().get(key, timeout=0.5)):
            return
        time.sleep(0.05)
    raise RuntimeError(f"{key} did not come up")


def _ranges(k: int) -> list[float]:
    rng = np.random.default_rng(k)
    r = rng.uniform(0.3, 2.5, 9)
    return [float(v) if v <= 2.0 else math.inf for v in r]


def latency(n: int, endpoint: str, log_dir: Path) -> dict[str, Any]:
    echo = ServiceProcess("echo", [], log_dir)
    # the echo is this script in another process, not a pfoa-soccer subcommand
    import subprocess

    echo_proc = subprocess.Popen(
        [sys.executable, __file__, "--role", "echo", "--endpoint", endpoint],
        stdin=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
    )
    del echo
    nav = ServiceProcess(
        "nav",
        ["nav", "--connect", endpoint, "--robot", "b1", "--goal", "50,0", "--planner", "pfoa",
         "--scenario-timeout", "0"],
        log_dir,
    ).start()  # fmt: skip
    out: dict[str, Any] = {}
    try:
        conf = make_config(ZenohEndpoints(mode="peer", connect=(endpoint,)))
        with zenoh.open(conf) as s:
            _wait_alive(s, "bench/alive/echo", 30)
            _wait_alive(s, keys.alive_key("field0", "nav", "b1"), 30)
            cond = threading.Condition()
            got: dict[str, int] = {"pong": -1, "wheels": -1}

            def on_pong(smp: zenoh.Sample) -> None:
                with cond:
                    got["pong"] = int.from_bytes(smp.payload.to_bytes()[:8], "little")
                    cond.notify()

            def on_wheels(smp: zenoh.Sample) -> None:
                msg = schemas.decode("wheels", smp.payload.to_bytes())
                with cond:
                    got["wheels"] = msg["tick"]
                    cond.notify()

            subs = [
                s.declare_subscriber("bench/pong", on_pong),
                s.declare_subscriber(keys.robot_key("field0", "b1", "wheels"), on_wheels),
            ]
            block = zenoh.CongestionControl.BLOCK
            ping = s.declare_publisher("bench/ping", congestion_control=block)
            ir_pub = s.declare_publisher(keys.robot_key("field0", "b1", "ir"), encoding=ENC,
                                         congestion_control=block)  # fmt: skip
            pose_pub = s.declare_publisher(keys.robot_key("field0", "b1", "pose"), encoding=ENC,
                                           congestion_control=block)  # fmt: skip
            clock = {"tick": 0, "time_s": 0.0, "dt_s": 0.05, "mode": "lockstep"}
            s.put(keys.field_key("field0", "clock"), schemas.encode("clock", clock), encoding=ENC)
            time.sleep(0.5)

            def wait_for(which: str, k: int) -> bool:
                deadline = time.monotonic() + 2.0
                with cond:
                    while got[which] < k:
                        left = deadline - time.monotonic()
                        if left <= 0:
                            return False
                        cond.wait(left)
                return True

            bare: list[float] = []
            for k in range(n + 100):
                t0 = time.perf_counter()
                ping.put(k.to_bytes(8, "little") + b"\0" * 56)  # 64 B
                if not wait_for("pong", k):
                    raise RuntimeError(f"ping {k} lost")
                if k >= 100:
                    bare.append(time.perf_counter() - t0)
            pipe: list[float] = []
            for k in range(1, n + 101):
                t = k * 0.05
                x = 0.001 * k
                t0 = time.perf_counter()
                ir_pub.put(schemas.encode("ir", {"tick": k, "time_s": t, "ranges_m": _ranges(k)}))
                pose_pub.put(schemas.encode("pose", {"tick": k, "time_s": t, "x_m": x, "y_m": 0.0,
                                                     "yaw_rad": 0.0, "vx_mps": 0.0, "vy_mps": 0.0,
                                                     "cov": [0.0] * 9}))  # fmt: skip
                if not wait_for("wheels", k):
                    raise RuntimeError(f"no command for tick {k}")
                if k > 100:
                    pipe.append(time.perf_counter() - t0)
            for reply in s.get(keys.robot_key("field0", "b1", "robot_state"), timeout=5.0,
                               consolidation=zenoh.ConsolidationMode.NONE):  # fmt: skip
                if reply.ok is not None:
                    st = schemas.decode("robot_state", reply.ok.payload.to_bytes())
                    out["nav_step_inside"] = st.get("step_time_us")
            for sub in subs:
                sub.undeclare()
        planner = make_planner("pfoa")
        step: list[float] = []
        for k in range(n + 100):
            r = _ranges(k)
            t0 = time.perf_counter()
            planner.step(r, (0.001 * k, 0.0, 0.0), (50.0, 0.0), 0.05)
            if k >= 100:
                step.append(time.perf_counter() - t0)
        out.update(bare_roundtrip=_stats_us(bare), sensor_to_command=_stats_us(pipe),
                   planner_step=_stats_us(step))  # fmt: skip
        bound = 2 * (out["bare_roundtrip"]["p99_us"] + out["planner_step"]["p99_us"])
        out["target_p99_us"] = bound
        out["target_met"] = out["sensor_to_command"]["p99_us"] <= bound
    finally:
        nav.stop()
        if echo_proc.stdin:
            echo_proc.stdin.close()
        try:
            echo_proc.wait(5)
        except subprocess.TimeoutExpired:
            echo_proc.kill()
    return out


_CLK_TCK = os.sysconf("SC_CLK_TCK")


class ChildCpu:
    """Polls ``/proc`` for this process's children (the match's services) and keeps, per child,
    a time series of (Unix time, CPU seconds = utime + stime): their CPU over the sim's loop
    window is read from it afterwards (:meth:`over`)."""

    def __init__(self, period_s: float = 0.1) -> None:
        self.period_s = period_s
        self.names: dict[int, str] = {}
        self.series: dict[int, list[tuple[float, float]]] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)

    def __enter__(self) -> ChildCpu:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()

    def _loop(self) -> None:
        me = os.getpid()
        while not self._stop.wait(self.period_s):
            now = time.time()
            for d in os.listdir("/proc"):
                if not d.isdigit():
                    continue
                try:
                    with open(f"/proc/{d}/stat") as f:
                        # fields after the command name (which may hold spaces): state ppid ...
                        rest = f.read().rsplit(")", 1)[1].split()
                except OSError:
                    continue
                if int(rest[1]) != me:
                    continue
                pid = int(d)
                if pid not in self.names or "/" in self.names[pid]:  # not yet exec'd: again
                    self.names[pid] = _service_name(pid)
                cpu = (int(rest[11]) + int(rest[12])) / _CLK_TCK  # utime, stime
                self.series.setdefault(pid, []).append((now, cpu))

    def over(self, t0: float, t1: float) -> dict[str, float]:
        """CPU seconds of each child between Unix times ``t0`` and ``t1`` (linear between
        samples; a child's series ends where it exited)."""
        out: dict[str, float] = {}
        for pid, ser in self.series.items():
            ts = [t for t, _ in ser]
            cs = [c for _, c in ser]
            name = self.names[pid]
            while name in out:
                name += "'"
            out[name] = float(np.interp(t1, ts, cs) - np.interp(t0, ts, cs))
        return out


def _service_name(pid: int) -> str:
    """``sim``, ``router``, ``nav b1,b2,…``: the ``pfoa-soccer`` subcommand of a child."""
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            argv = f.read().decode(errors="replace").split("\0")
    except OSError:
        return str(pid)
    if "services.cli" not in argv:
        return " ".join(argv[:3])
    sub = argv[argv.index("services.cli") + 1 :]
    if sub and sub[0] == "nav" and "--robots" in sub:
        return f"nav {sub[sub.index('--robots') + 1]}"
    return sub[0] if sub else str(pid)


def rtf(
    scenario: str,
    control_dt_s: float,
    duration_s: float,
    log_root: Path,
    *,
    inproc: bool = True,
    nav_processes: int | None = None,
) -> dict[str, Any]:
    import dataclasses

    from services.match import run_match
    from sim.scenarios import load_scenario

    sc = dataclasses.replace(
        load_scenario(scenario), duration_s=duration_s, control_dt_s=control_dt_s
    )
    out_dir = log_root / f"{scenario}-{control_dt_s}"
    t0 = time.monotonic()
    sim_args = ("--duration", str(duration_s), "--control-dt", str(control_dt_s))
    kw: dict[str, Any] = {} if nav_processes is None else {"max_nav_processes": nav_processes}
    with ChildCpu() as cpu:
        run_match(sc, seed=0, out_dir=out_dir, progress=False, scenario_ref=scenario,
                  referee=False, extra_sim_args=sim_args, **kw)  # fmt: skip
    wall = time.monotonic() - t0
    stats = json.loads((out_dir / "sim_stats.json").read_text())
    sim_s = float(stats["sim_time_s"])
    loop_cpu = cpu.over(stats["loop_start_unix_s"], stats["loop_end_unix_s"])
    cpu_per_sim_s = {k: v / sim_s for k, v in sorted(loop_cpu.items())}
    row = {
        "scenario": scenario,
        "robots": len(sc.robots),
        "navigated": len(sc.navigated),
        "control_hz": 1.0 / control_dt_s,
        "sim_time_s": stats["sim_time_s"],
        "loop_wall_s": stats["loop_wall_s"],
        "real_time_factor": stats["real_time_factor"],
        "late_commands": sum(stats["late_commands"].values()),
        "match_wall_s_incl_startup": wall,
        "cpu_s_per_sim_s": cpu_per_sim_s,
        "sim_loop_cpu_s_per_sim_s": stats["loop_cpu_s"] / sim_s,
        "load_average": os.getloadavg(),
    }
    ticks = max(1, round(stats["sim_time_s"] / control_dt_s))
    row["per_tick_ms"] = {k: v / ticks * 1e3 for k, v in stats.get("loop_time_split_s", {}).items()}
    if not inproc:
        return row
    # the same scenario and seed in this process, one thread, no Zenoh: the ceiling the
    # transport is measured against (same run, same machine load)
    from sim.runner import run_inproc

    t1 = time.perf_counter()
    in_run = run_inproc(sc, seed=0)
    inproc_wall = time.perf_counter() - t1
    row.update(
        inproc_sim_time_s=in_run.end_time_s,
        inproc_wall_s=inproc_wall,
        inproc_real_time_factor=in_run.end_time_s / inproc_wall,
    )
    return row


def _latency_report(n: int, tmp: Path) -> dict[str, Any]:
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    router = ServiceProcess("router", ["router", "--listen", endpoint], tmp).start()
    try:
        if not wait_port("127.0.0.1", port, 30, router.alive):
            raise RuntimeError("router did not start")
        lat = latency(n, endpoint, tmp)
    finally:
        router.stop()
    print(f"{'path':<22}{'median µs':>12}{'p99 µs':>12}")
    for k in ("bare_roundtrip", "planner_step", "sensor_to_command"):
        print(f"{k:<22}{lat[k]['median_us']:>12.1f}{lat[k]['p99_us']:>12.1f}")
    inside = lat.get("nav_step_inside")
    if inside:
        print(f"{'  of which in nav':<22}{inside['median']:>12.1f}{inside['p99']:>12.1f}"
              "   (planner + encode + put, last 1000 poses)")  # fmt: skip
    verdict = "met" if lat["target_met"] else "NOT met"
    bound = lat["target_p99_us"]
    print(
        f"target: sensor_to_command p99 ≤ 2 × (bare p99 + planner p99) = {bound:.1f} µs → {verdict}"
    )
    return lat


def _print_rtf(rows: list[dict[str, Any]]) -> None:
    print(f"\n{'scenario':<16}{'robots':>7}{'nav':>5}{'Hz':>5}", end="")
    print(f"{'sim s':>8}{'wall s':>8}{'RTF':>8}{'late':>6}{'in-proc RTF':>13}")
    for r in rows:
        inproc = r.get("inproc_real_time_factor")
        ceiling = "-" if inproc is None else f"{inproc:.2f}"
        print(f"{r['scenario']:<16}{r['robots']:>7}{r['navigated']:>5}{r['control_hz']:>5.0f}"
              f"{r['sim_time_s']:>8.1f}{r['loop_wall_s']:>8.2f}{r['real_time_factor']:>8.2f}"
              f"{r['late_commands']:>6}{ceiling:>13}")  # fmt: skip
    print("per tick, ms (the sim's loop):")
    for r in rows:
        split = ", ".join(f"{k.removesuffix('_s')} {v:.2f}" for k, v in r["per_tick_ms"].items())
        print(f"  {r['scenario']:<14}{split}")
    print("CPU seconds per simulated second over the sim's loop, per process:")
    for r in rows:
        cpu = r["cpu_s_per_sim_s"]
        navs = sum(v for k, v in cpu.items() if k.startswith("nav"))
        others = ", ".join(f"{k} {v:.2f}" for k, v in cpu.items() if not k.startswith("nav"))
        print(f"  {r['scenario']:<14}total {sum(cpu.values()):.2f}: {others}, navs {navs:.2f} "
              f"({', '.join(f'{v:.2f}' for k, v in cpu.items() if k.startswith('nav'))}); "
              f"load average {r['load_average'][0]:.1f}")  # fmt: skip
    print("targets: 6 robots ≥ 20× real time; 22 robots at 50 Hz ≥ 1× real time")
    print("in-proc: the same scenario and seed in this process (one thread, no Zenoh)")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--role", default="bench", choices=("bench", "echo"))
    ap.add_argument("--endpoint", default=None)
    ap.add_argument("--n", type=int, default=2000, help="round trips per measurement")
    ap.add_argument("--skip-rtf", action="store_true")
    ap.add_argument("--skip-latency", action="store_true")
    ap.add_argument(
        "--no-inproc",
        action="store_true",
        help="skip the in-process ceiling of each match (it is the slow part)",
    )
    ap.add_argument(
        "--only", choices=("soccer-movers", "soccer-22"), default=None, help="run this match only"
    )
    ap.add_argument(
        "--duration",
        type=float,
        default=None,
        help="simulated seconds of each match (default: 30 and 20)",
    )
    ap.add_argument(
        "--nav-processes",
        type=int,
        default=None,
        help="nav processes of a match (default: the match runner's)",
    )
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0.0):
        ap.error(f"--duration must be finite and > 0, got {args.duration}")
    if args.nav_processes is not None and args.nav_processes < 1:
        ap.error(f"--nav-processes must be >= 1, got {args.nav_processes}")
    if args.role == "echo":
        return _echo(args.endpoint)
    tmp = Path(tempfile.mkdtemp(prefix="bench-zenoh-"))
    report: dict[str, Any] = {}
    if not args.skip_latency:
        report["latency"] = _latency_report(args.n, tmp)
    if not args.skip_rtf:
        matches = [("soccer-movers", 0.05, 30.0), ("soccer-22", 0.02, 20.0)]
        report["rtf"] = [
            rtf(name, dt, dur if args.duration is None else args.duration, tmp,
                inproc=not args.no_inproc, nav_processes=args.nav_processes)
            for name, dt, dur in matches
            if args.only in (None, name)
        ]  # fmt: skip
        _print_rtf(report["rtf"])
    if args.out:
        args.out.write_text(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
