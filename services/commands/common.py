"""Arguments every service shares: Zenoh endpoints, config file, field."""

from __future__ import annotations

import argparse
from pathlib import Path

from services.transport import ZenohEndpoints, split_endpoints

DEFAULT_ROUTER = "tcp/127.0.0.1:7447"


def add_zenoh_args(p: argparse.ArgumentParser, *, default_mode: str = "peer") -> None:
    g = p.add_argument_group("zenoh")
    g.add_argument("--config", type=Path, help="Zenoh JSON5 config file (deploy/zenoh/*.json5)")
    g.add_argument(
        "--zenoh-mode",
        dest="zenoh_mode",
        choices=("peer", "client", "router"),
        default=None,
        help=f"session mode (default: the --config file's mode, else {default_mode})",
    )
    p.set_defaults(default_zenoh_mode=default_mode)
    g.add_argument(
        "--connect",
        action="append",
        metavar="ENDPOINT",
        help=f"endpoint(s) to connect to, e.g. {DEFAULT_ROUTER} (repeatable, comma-separated)",
    )
    g.add_argument("--listen", action="append", metavar="ENDPOINT", help="endpoint(s) to listen on")
    g.add_argument(
        "--multicast", action="store_true", help="enable multicast scouting (off by default)"
    )
    g.add_argument(
        "--router-timeout",
        type=float,
        default=30.0,
        metavar="S",
        help="give up (one line, exit 1) when no router is reachable after S seconds (default 30)",
    )
    p.add_argument("--field", default="field0", help="field name in the key space (default field0)")


def zenoh_endpoints(
    args: argparse.Namespace, *, default_connect: tuple[str, ...] = ()
) -> ZenohEndpoints:
    connect = split_endpoints(args.connect)
    if not connect and not args.config:
        connect = default_connect
    mode = args.zenoh_mode
    if mode is None and args.config:
        import json

        import zenoh

        try:
            mode = json.loads(zenoh.Config.from_file(str(args.config)).get_json("mode"))
        except Exception:  # no mode in the file (or unreadable: make_config will say so)
            mode = None
    return ZenohEndpoints(
        mode=mode or args.default_zenoh_mode,
        connect=connect,
        listen=split_endpoints(args.listen),
        config_file=args.config,
        multicast=args.multicast,
        router_timeout_s=getattr(args, "router_timeout", 30.0),
    )
