"""``pfoa-soccer view``: the field console in the browser (live over Zenoh, or a recording)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from services.commands.common import DEFAULT_ROUTER, add_zenoh_args, zenoh_endpoints


def _host_port(text: str) -> tuple[str, int]:
    host, sep, port = text.rpartition(":")
    if not sep or not port.isdigit():
        raise argparse.ArgumentTypeError(f"expected HOST:PORT, not {text!r}")
    return host or "127.0.0.1", int(port)


def register(sub: Any) -> None:
    p = sub.add_parser(
        "view",
        help="the field console: watch a field live in the browser (or open a recording)",
        description="Serve the field console: a web page that shows the field live over Zenoh "
        "(robots, IR rays, goals, trails, contacts, the referee's score and events, the clock) "
        "and puts a goal where you click; or, with --open, plays a recording or a run folder.",
    )
    add_zenoh_args(p, default_mode="client")
    p.add_argument(
        "--http",
        type=_host_port,
        default=("127.0.0.1", 8080),
        metavar="HOST:PORT",
        help="where the page is served (default 127.0.0.1:8080)",
    )
    p.add_argument(
        "--open",
        type=Path,
        default=None,
        metavar="FILE.mcap|RUN_DIR",
        help="play a recording or a run folder instead of a live field",
    )
    p.add_argument(
        "--nice",
        type=int,
        default=10,
        help="lower the console's CPU priority by this much (default 10: on a busy machine the "
        "match it watches goes first; 0 leaves it as is)",
    )
    p.set_defaults(func=_view)


def _view(args: argparse.Namespace) -> int:
    from services.viewer.server import ViewerConfig, main

    if args.open is not None and not args.open.exists():
        print(f"error: no such recording or run folder: {args.open}", file=sys.stderr)
        return 2
    host, port = args.http
    return main(
        ViewerConfig(
            field=args.field,
            zenoh=zenoh_endpoints(args, default_connect=(DEFAULT_ROUTER,)),
            http_host=host,
            http_port=port,
            open_path=args.open,
            nice=max(0, args.nice),
        )
    )
