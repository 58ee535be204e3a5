"""The ``pfoa-soccer`` command line: argument parsing only; each subcommand calls a typed main.

Subcommands live in ``services.commands``: each module there exposes ``register(subparsers)``,
which adds its parser and sets ``func`` to a callable taking the parsed namespace and returning an
exit code.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import logging
import os
import sys
from collections.abc import Sequence

__all__ = ["main"]

# module names under services.commands, in the order ``--help`` lists them
_COMMANDS = (
    "run",
    "scenarios",
    "router",
    "sim",
    "nav",
    "localize",
    "referee",
    "record",
    "view",
    "animate",
    "bench",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pfoa-soccer",
        description="Multi-robot soccer over Zenoh with PFOA navigation.",
    )
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more logging")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in _COMMANDS:
        try:
            module = importlib.import_module(f"services.commands.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"services.commands.{name}":
                raise
            continue  # not built yet
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    import signal

    from services.lifecycle import die_with_parent

    # A service started by `pfoa-soccer run` ends with it.  The kernel's signal comes only when
    # the parent died abruptly (a parent that ends normally, or on SIGTERM/SIGHUP/Ctrl-C, has
    # stopped its services itself first), so it is SIGKILL: a graceful stop could wait on a
    # router that died with the parent.  The referee stores an event before it publishes it,
    # so nothing published is lost.
    die_with_parent(signal.SIGKILL)
    parser = build_parser()
    args = parser.parse_args(argv)
    level = logging.WARNING - 10 * min(args.verbose, 2)
    logging.basicConfig(level=level, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    from services.transport import RouterUnreachableError

    try:
        rc = int(args.func(args))
        sys.stdout.flush()  # here, so that a reader that left is handled below
        return rc
    except KeyboardInterrupt:
        return 130
    except RouterUnreachableError as exc:  # one line, no traceback
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # `pfoa-soccer ... | head`: the reader left; say nothing more
        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
