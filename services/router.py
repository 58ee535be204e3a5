"""The field's Zenoh router: a zenoh-python session in mode "router" (zenohd is not packaged)."""

from __future__ import annotations

import dataclasses
import logging
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import zenoh

from schemas import keys
from services.lifecycle import StopFlag
from services.transport import ZenohEndpoints, make_config

__all__ = ["RouterConfig", "main"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RouterConfig:
    zenoh: ZenohEndpoints = dataclasses.field(
        default_factory=lambda: ZenohEndpoints(mode="router", listen=("tcp/127.0.0.1:7447",))
    )
    field: str = "field0"
    name: str = "main"


def main(config: RouterConfig, stop: StopFlag | None = None) -> int:
    stop = stop or StopFlag()
    ep = config.zenoh
    if ep.mode != "router":
        ep = ZenohEndpoints(
            mode="router",
            connect=ep.connect,
            listen=ep.listen,
            config_file=ep.config_file,
            multicast=ep.multicast,
            extra_json5=ep.extra_json5,
        )
    try:
        session_cm = zenoh.open(make_config(ep))
    except zenoh.ZError as exc:
        where = ", ".join(ep.listen) or f"the endpoints of {ep.config_file}"
        why = "address in use" if "in use" in str(exc) else str(exc).splitlines()[0][:160]
        print(f"router: cannot listen on {where}: {why}", file=sys.stderr, flush=True)
        return 1
    with session_cm as session:
        token = session.liveliness().declare_token(
            keys.alive_key(config.field, "router", config.name)
        )
        actual = _actual_endpoints(ep.listen)
        log.info("router %s up (zid %s), listening on %s", config.name, session.zid(), actual)
        print(f"router ready: {', '.join(actual) or '(config file endpoints)'}", flush=True)
        try:
            while not stop.wait(0.5):
                pass
        finally:
            token.undeclare()
    log.info("router %s stopped", config.name)
    return 0


def _actual_endpoints(listen: tuple[str, ...]) -> list[str]:
    """``listen`` with each port 0 replaced by the port this process actually listens on
    (found among its own listening TCP sockets, /proc on Linux; left as is elsewhere)."""
    if not any(e.rsplit(":", 1)[-1] == "0" for e in listen):
        return list(listen)
    ports = sorted(_own_listening_ports())
    out = []
    for e in listen:
        head, _, port = e.rpartition(":")
        if port == "0" and ports:
            out.append(f"{head}:{ports.pop(0)}")
        else:
            out.append(e)
    return out


def _own_listening_ports() -> set[int]:
    """The TCP ports this process has sockets listening on (Linux /proc)."""
    inodes = set()
    fd_dir = Path("/proc/self/fd")
    try:
        for fd in fd_dir.iterdir():
            try:
                target = os.readlink(fd)
            except OSError:
                continue
            if target.startswith("socket:["):
                inodes.add(target[8:-1])
    except OSError:
        return set()
    ports = set()
    for table in ("/proc/self/net/tcp", "/proc/self/net/tcp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            cols = line.split()
            if len(cols) > 9 and cols[3] == "0A" and cols[9] in inodes:  # 0A: LISTEN
                ports.add(int(cols[1].rsplit(":", 1)[1], 16))
    return ports
