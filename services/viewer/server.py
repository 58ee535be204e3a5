"""``pfoa-soccer view``: the field console — one static page and a WebSocket (aiohttp).

The page (``static/``, plain JavaScript on a canvas, no build step) connects to ``/ws``; the
server pushes the field's state ``push_hz`` times a second and takes the page's requests: show
one robot's planner, put a goal, and — for a recording — play, pause, seek and speed.
``/api/state`` answers the same state as JSON (for scripts).
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import json
import logging
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import zenoh
from aiohttp import WSMsgType, web

from services.lifecycle import StopFlag
from services.transport import ZenohEndpoints, make_config
from services.viewer.sources import FileSource, LiveSource, load_run
from services.viewer.state import FieldState

__all__ = ["ViewerConfig", "main"]

log = logging.getLogger(__name__)

STATIC_DIR = Path(__file__).with_name("static")


@dataclass(frozen=True)
class ViewerConfig:
    field: str = "field0"
    zenoh: ZenohEndpoints = dataclasses.field(default_factory=ZenohEndpoints)
    http_host: str = "127.0.0.1"
    http_port: int = 8080
    open_path: Path | None = None  # a recording (.mcap) or a run folder: play it, no Zenoh
    push_hz: float = 10.0
    goal_confirm_s: float = 2.0
    nice: int = 10  # the console yields the CPU to the match it watches (os.nice; 0: as is)


def _clean(x: Any) -> Any:
    """JSON has no infinity or NaN: they travel as null."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    return x


def _dumps(msg: dict[str, Any]) -> str:
    try:
        return json.dumps(msg, allow_nan=False, separators=(",", ":"))
    except ValueError:
        return json.dumps(_clean(msg), allow_nan=False, separators=(",", ":"))


class Console:
    """The web app around one source and its state."""

    def __init__(self, config: ViewerConfig, state: FieldState, source: Any) -> None:
        self.config = config
        self.state = state
        self.source = source
        self.clients: dict[web.WebSocketResponse, int] = {}  # → scenario version it has
        self.selected: str | None = None
        self.app = web.Application()
        self.app.add_routes(
            [
                web.get("/", self.index),
                web.get("/ws", self.websocket),
                web.get("/api/state", self.api_state),
                web.get("/favicon.ico", self.no_icon),
                web.static("/static", STATIC_DIR),
            ]
        )

    async def index(self, request: web.Request) -> web.FileResponse:
        return web.FileResponse(STATIC_DIR / "index.html")

    async def no_icon(self, request: web.Request) -> web.Response:
        return web.Response(status=204)

    def _frame(self) -> dict[str, Any]:
        snap = self.state.snapshot(self.selected)
        snap["live"] = bool(self.source.live)
        snap["playback"] = self.source.playback()
        return snap

    async def api_state(self, request: web.Request) -> web.Response:
        snap = self._frame()
        snap["scenario"] = self.state.scenario
        return web.Response(text=_dumps(snap), content_type="application/json")

    async def websocket(self, request: web.Request) -> web.WebSocketResponse:
        ws = web.WebSocketResponse(heartbeat=20.0)
        await ws.prepare(request)
        self.clients[ws] = -1
        loop = asyncio.get_running_loop()
        try:
            async for m in ws:
                if m.type != WSMsgType.TEXT:
                    continue
                try:
                    msg = json.loads(m.data)
                except ValueError:
                    continue
                await self._handle(ws, msg, loop)
        finally:
            self.clients.pop(ws, None)
        return ws

    async def _handle(
        self, ws: web.WebSocketResponse, msg: dict[str, Any], loop: asyncio.AbstractEventLoop
    ) -> None:
        what = msg.get("type")
        if what == "select":
            rid = msg.get("robot")
            self.selected = rid if isinstance(rid, str) else None
            await loop.run_in_executor(None, self.source.select, self.selected)
        elif what == "goal":
            try:
                rid, x, y = str(msg["robot"]), float(msg["x_m"]), float(msg["y_m"])
            except (KeyError, TypeError, ValueError):
                return
            result = await loop.run_in_executor(None, self.source.put_goal, rid, x, y)
            await ws.send_str(_dumps(result))
        elif what in ("play", "pause", "seek", "speed"):
            self.source.control(msg)

    async def push(self, stop: StopFlag) -> None:
        period = 1.0 / self.config.push_hz
        last = time.monotonic()
        while not stop.is_set():
            await asyncio.sleep(period)
            now = time.monotonic()
            self.source.advance(now - last)
            last = now
            if not self.clients:
                self.state.absorb()  # keeps the scenario current for the source
                continue
            text = _dumps(self._frame())
            version = self.state.scenario_version
            for ws, seen in list(self.clients.items()):
                try:
                    if seen != version and version > 0:  # the scenario, once it is known
                        scen = {"type": "scenario", "scenario": self.state.scenario}
                        await ws.send_str(_dumps(scen))
                        self.clients[ws] = version
                    await ws.send_str(text)
                except (ConnectionError, RuntimeError):
                    self.clients.pop(ws, None)


async def _serve(config: ViewerConfig, console: Console, stop: StopFlag) -> None:
    runner = web.AppRunner(console.app, access_log=None)
    await runner.setup()
    site = web.TCPSite(runner, config.http_host, config.http_port)
    await site.start()
    print(f"field console: http://{config.http_host}:{config.http_port}/", flush=True)
    pusher = asyncio.create_task(console.push(stop))
    try:
        while not stop.is_set():
            await asyncio.sleep(0.1)
    finally:
        pusher.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await pusher
        for ws in list(console.clients):
            await ws.close()
        await runner.cleanup()


def main(config: ViewerConfig, stop: StopFlag | None = None) -> int:
    """Serve the console until stopped: live over Zenoh, or playing ``open_path``."""
    stop = stop or StopFlag()
    if config.nice > 0:
        os.nice(config.nice)  # an observer: under load the control loops go first
    state = FieldState(config.field)
    with contextlib.ExitStack() as stack:
        source: Any
        if config.open_path is not None:
            messages, name = load_run(config.open_path)
            source = FileSource(messages, state, name)
        else:
            session = stack.enter_context(zenoh.open(make_config(config.zenoh)))
            source = LiveSource(session, config.field, state, goal_confirm_s=config.goal_confirm_s)
            stack.callback(source.close)
        asyncio.run(_serve(config, Console(config, state, source), stop))
    return 0
