"""What attaching the field console costs a lockstep match: real-time factor with and without.

    .venv/bin/python benchmarks/bench_viewer.py [--scenario soccer-movers] [--pairs 2] [--out FILE]

Each pair runs the same match (router, referee, nav services, sim; lockstep) twice, alternating
which goes first: once alone, once with ``pfoa-soccer view`` attached to the router and a
WebSocket client on its page (as a browser would be) that has selected robot ``b1``, so that
robot's ``nav/debug`` is published too.  The figure is the sim loop's real-time factor
(``sim_stats.json``), which leaves out start-up.  Target: the viewer slows the match by ≤ 10 %
(median RTF with / median RTF without ≥ 0.90).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import resource
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import aiohttp

from services.match import run_match
from services.procs import ServiceProcess, free_port, wait_port
from sim.scenarios import load_scenario


class PageClient:
    """A WebSocket client on the console's page: counts the frames pushed to it."""

    def __init__(self, url: str, select: str) -> None:
        self.url, self.select = url, select
        self.frames = 0
        self.debug_frames = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=lambda: asyncio.run(self._run()), daemon=True)
        self._thread.start()

    async def _run(self) -> None:
        async with aiohttp.ClientSession() as http, http.ws_connect(self.url) as ws:
            await ws.send_str(json.dumps({"type": "select", "robot": self.select}))
            while not self._stop.is_set():
                try:
                    msg = await ws.receive(timeout=0.5)
                except TimeoutError:
                    continue
                if msg.type != aiohttp.WSMsgType.TEXT:
                    break
                data = json.loads(msg.data)
                if data.get("type") == "state":
                    self.frames += 1
                    self.debug_frames += data.get("debug") is not None

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5.0)


def _cpu_s(pid: int) -> float:
    """User + system CPU seconds of a live process (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _children_cpu_s() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def one_match(scenario_name: str, with_viewer: bool, tmp: Path) -> dict[str, Any]:
    scenario = load_scenario(scenario_name)
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    logs = tmp / "logs"
    procs = []
    client = None
    viewer = None
    cpu0 = _children_cpu_s()
    row: dict[str, Any] = {}
    try:
        router = ServiceProcess("router", ["router", "--listen", endpoint], logs).start()
        procs.append(router)
        assert wait_port("127.0.0.1", port, 30.0, router.alive)
        if with_viewer:
            http = free_port()
            viewer = ServiceProcess(
                "view", ["view", "--connect", endpoint, "--http", f"127.0.0.1:{http}"], logs
            ).start()
            procs.append(viewer)
            assert wait_port("127.0.0.1", http, 30.0, viewer.alive)
            client = PageClient(f"http://127.0.0.1:{http}/ws", "b1")
        out = tmp / ("with" if with_viewer else "without")
        t0 = time.monotonic()
        run_match(scenario, seed=0, out_dir=out, progress=False, router=endpoint)
        wall = time.monotonic() - t0
        stats = json.loads((out / "sim_stats.json").read_text())
        row = {
            "viewer": with_viewer,
            "load_1min": os.getloadavg()[0],
            "rtf": float(stats["real_time_factor"]),
            "loop_wall_s": float(stats["loop_wall_s"]),
            "match_wall_s": wall,
        }
        if client is not None and viewer is not None and viewer.proc is not None:
            row["frames"] = client.frames
            row["frames_with_debug"] = client.debug_frames
            row["viewer_cpu_s"] = _cpu_s(viewer.proc.pid)
    finally:
        if client is not None:
            client.close()
        for p in reversed(procs):
            p.stop()
    # every process of the match, the router and the viewer, from start-up to exit
    row["all_cpu_s"] = _children_cpu_s() - cpu0
    return row


def main() -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--scenario", default="soccer-movers")
    ap.add_argument("--pairs", type=int, default=2)
    ap.add_argument("--out", type=Path, default=None, help="write the rows as JSON here")
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-viewer-") as d:
        for i in range(args.pairs):
            order = (False, True) if i % 2 == 0 else (True, False)
            for with_viewer in order:
                row = one_match(args.scenario, with_viewer, Path(d) / f"{i}")
                rows.append(row)
                print(json.dumps(row), flush=True)
    without = statistics.median(r["rtf"] for r in rows if not r["viewer"])
    with_ = statistics.median(r["rtf"] for r in rows if r["viewer"])
    ratio = with_ / without
    print(f"median RTF without a viewer {without:.2f} x, with {with_:.2f} x: ratio {ratio:.3f}")
    cpu_without = statistics.median(r["all_cpu_s"] for r in rows if not r["viewer"])
    cpu_with = statistics.median(r["all_cpu_s"] for r in rows if r["viewer"])
    viewer_cpu = statistics.median(r["viewer_cpu_s"] for r in rows if r["viewer"])
    print(
        f"median CPU of all processes: {cpu_without:.1f} s without, {cpu_with:.1f} s with "
        f"(+{100 * (cpu_with / cpu_without - 1):.1f} %), of which the viewer {viewer_cpu:.1f} s"
    )
    print(f"target ratio >= 0.90: {'met' if ratio >= 0.90 else 'NOT met'}")
    if args.out:
        args.out.write_text(json.dumps({"rows": rows, "ratio": ratio}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
