"""``pfoa-soccer record`` and ``pfoa-soccer replay``: a field to MCAP and back onto Zenoh."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from services.commands.common import DEFAULT_ROUTER, add_zenoh_args, zenoh_endpoints


def register(sub: Any) -> None:
    r = sub.add_parser(
        "record",
        help="record every sample on soccer/{field}/** to an MCAP file",
        description="Record every sample on soccer/{field}/** to MCAP: one channel per key, the "
        "payload as published, the key's JSON Schema attached, Zenoh timestamps. Stops on "
        "Ctrl-C / SIGTERM, after --duration, or at the referee's match_end event.",
    )
    add_zenoh_args(r)
    r.add_argument("--out", type=Path, required=True, metavar="FILE.mcap")
    r.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    r.add_argument(
        "--until-match-end",
        action="store_true",
        help="stop once the referee publishes its match_end event",
    )
    r.add_argument(
        "--id",
        default="recorder",
        help="holds the liveliness token alive/recorder/ID while recording (a sim started with "
        "--wait-for recorder/ID waits for it)",
    )
    r.set_defaults(func=_record)
    p = sub.add_parser(
        "replay",
        help="republish an MCAP recording on Zenoh with its timing",
        description="Republish a recording made by `pfoa-soccer record` on Zenoh, each message "
        "at its recorded time (divided by --speed), and answer the recorded scenario, so viewers, "
        "referees and `zenoh get` see it as live.",
    )
    add_zenoh_args(p)
    p.set_defaults(field=None)
    p.add_argument("file", type=Path, metavar="FILE.mcap")
    p.add_argument(
        "--speed", type=float, default=1.0, help="time factor (2: twice as fast; 0: no waits)"
    )
    p.add_argument(
        "--wait-subscribers",
        default="clock,truth,contacts",
        metavar="KINDS",
        help="before the first message, wait until these field keys have a subscriber "
        "(comma-separated; '' to not wait; default: %(default)s, what a console and a referee "
        "subscribe)",
    )
    p.add_argument(
        "--wait-timeout",
        type=float,
        default=10.0,
        metavar="S",
        help="wait at most this long for them, then warn and replay all the same",
    )
    p.add_argument(
        "--start-delay", type=float, default=0.0, metavar="S", help="then wait this long too"
    )
    p.set_defaults(func=_replay)


def _record(args: argparse.Namespace) -> int:
    from services.recording import RecordConfig, main_record

    return main_record(
        RecordConfig(
            out=args.out,
            field=args.field,
            zenoh=zenoh_endpoints(args, default_connect=(DEFAULT_ROUTER,)),
            max_duration_s=args.duration,
            until_match_end=args.until_match_end,
            token_id=args.id,
        )
    )


def _replay(args: argparse.Namespace) -> int:
    from schemas import keys
    from services.recording import ReplayConfig, main_replay

    if not args.file.is_file():
        print(f"error: no such recording: {args.file}")
        return 2
    if args.speed < 0:
        print("error: --speed must be >= 0")
        return 2
    for option, value in (
        ("--wait-timeout", args.wait_timeout),
        ("--start-delay", args.start_delay),
    ):
        if not (math.isfinite(value) and value >= 0):  # inf: a wait without end (or an overflow)
            print(f"error: {option} must be a finite number >= 0")
            return 2
    wait = tuple(k.strip() for k in args.wait_subscribers.split(",") if k.strip())
    for kind in wait:
        try:
            keys.field_key("f", kind)
        except ValueError as exc:
            print(f"error: --wait-subscribers: {exc}")
            return 2
    return main_replay(
        ReplayConfig(
            path=args.file,
            speed=args.speed,
            field=args.field,
            zenoh=zenoh_endpoints(args, default_connect=(DEFAULT_ROUTER,)),
            wait_subscribers=wait,
            wait_subscribers_s=args.wait_timeout,
            start_delay_s=args.start_delay,
        )
    )
