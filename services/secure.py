"""The secure deployment profile: credentials, per-principal Zenoh configs and the router's ACL.

A *roster* (field name + robot ids) defines the principals:

==================  ==========================================================================
principal           may
==================  ==========================================================================
``sim``             put every robot's ir/gps/imu/pose/goal and the field's clock/truth/contacts;
                    subscribe ``robot/*/cmd/wheels``; answer scenario, robot state, log queries
``nav-{id}``        put only ``robot/{id}/cmd/**`` and ``robot/{id}/nav/**``; subscribe its own
                    ir/goal/imu, every robot's pose (its peers) and the clock; query the
                    scenario and its own liveliness token; answer its state
``robot-{id}``      a real robot: put its own ir/gps/imu/pose; subscribe its own cmd/wheels
``localize-{id}``   subscribe its own gps/imu/cmd/wheels; put its own pose
``referee``         put only ``referee/**``; subscribe truth/contacts/clock; query ``log/**``;
                    answer ``referee/**``
``viewer``          subscribe and query anything under ``soccer/{field}/``; put nothing
``recorder``        what a viewer may, and hold its own ``alive/recorder/*`` token (a match
                    waits for it before the first tick); put nothing
==================  ==========================================================================

Every principal authenticates twice: mutual TLS (a certificate with its name as the common name,
signed by the field's CA) and user/password (its name and a random password).  The router listens
on TLS only and its ACL (default deny) matches a principal only when *both* its certificate's
common name and its user name are the principal's name.  Services run as Zenoh *clients* so that
everything goes through the router, where the ACL is enforced (a peer would open direct links).

:func:`make_credentials` writes the CA, certificates, the router's password dictionary and one
rendered JSON5 config per principal (from the templates in ``deploy/secure/``) into a directory
(``deploy/secure/generated/``, git-ignored).  It is incremental: the CA and existing principals
keep their keys and passwords; new robots are added, removed ones dropped.  Keys, passwords and
configs holding passwords are written with mode 0600 and never printed or logged.

``python -m services.secure --robots b1,y1 --out deploy/secure/generated`` (or
``deploy/secure/make-credentials.sh``) creates them; ``pfoa-soccer run --secure`` uses them.
"""

from __future__ import annotations

import argparse
import ipaddress
import json
import os
import re
import secrets
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = [
    "DEFAULT_DIR",
    "TEMPLATE_DIR",
    "Principal",
    "Roster",
    "SecureProfile",
    "acl",
    "ensure_credentials",
    "load_profile",
    "make_credentials",
    "principals",
]

TEMPLATE_DIR = Path(__file__).resolve().parents[1] / "deploy" / "secure"
DEFAULT_DIR = TEMPLATE_DIR / "generated"
ROSTER_FILE = "roster.json"
DICTIONARY_FILE = "users.txt"
CERT_DAYS = 825  # well under browsers' old limit; rustls checks validity dates

_NAME_RE = re.compile(r"[a-z0-9_-]{1,64}")
_SECRET_MODE = 0o600

#: roles and the JSON5 template each renders from
_TEMPLATES = {
    "router": "router.json5",
    "sim": "service.json5",
    "referee": "service.json5",
    "nav": "service.json5",
    "localize": "service.json5",
    "robot": "robot.json5",
    "viewer": "viewer.json5",
    "recorder": "viewer.json5",  # a viewer's config: a client that only listens and asks
}

# message classes of the Zenoh 1.x ACL
_PUT = ["put", "delete"]
_SUB = ["declare_subscriber"]
_QRY = ["declare_queryable"]


def _check_name(what: str, name: str) -> str:
    if not isinstance(name, str) or _NAME_RE.fullmatch(name) is None:
        raise ValueError(f"{what} {name!r} must match [a-z0-9_-]+ (at most 64 characters)")
    return name


@dataclass(frozen=True)
class Roster:
    """Who may join a field: its robots (each gets nav/robot/localize principals) and viewers."""

    robots: tuple[str, ...]
    field: str = "field0"
    viewers: tuple[str, ...] = ("viewer",)
    hosts: tuple[str, ...] = ("127.0.0.1", "localhost")  # names in the router's certificate

    def __post_init__(self) -> None:
        _check_name("field", self.field)
        for r in self.robots:
            _check_name("robot id", r)
        for v in self.viewers:
            _check_name("viewer", v)
        if len(set(self.robots)) != len(self.robots):
            raise ValueError(f"duplicate robot ids in {self.robots}")
        if not self.hosts:
            raise ValueError("the router certificate needs at least one host name or address")

    def to_json(self) -> dict[str, Any]:
        return {
            "field": self.field,
            "robots": list(self.robots),
            "viewers": list(self.viewers),
            "hosts": list(self.hosts),
        }

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> Roster:
        return cls(
            robots=tuple(d["robots"]),
            field=d.get("field", "field0"),
            viewers=tuple(d.get("viewers", ("viewer",))),
            hosts=tuple(d.get("hosts", ("127.0.0.1", "localhost"))),
        )

    def extended(self, robots: Iterable[str]) -> Roster:
        """This roster with ``robots`` added (order kept, no duplicates)."""
        merged = list(self.robots) + [r for r in robots if r not in self.robots]
        return Roster(tuple(merged), self.field, self.viewers, self.hosts)


@dataclass(frozen=True)
class Principal:
    name: str  # user name and certificate common name
    role: str  # sim, referee, nav, localize, robot, viewer, recorder
    robot: str | None = None

    @property
    def template(self) -> str:
        return _TEMPLATES[self.role]


def principals(roster: Roster) -> list[Principal]:
    """Every principal of ``roster`` (the router is not one: it holds the dictionary)."""
    out = [
        Principal("sim", "sim"),
        Principal("referee", "referee"),
        Principal("recorder", "recorder"),
    ]
    for r in roster.robots:
        out += [
            Principal(f"nav-{r}", "nav", r),
            Principal(f"robot-{r}", "robot", r),
            Principal(f"localize-{r}", "localize", r),
        ]
    out += [Principal(v, "viewer") for v in roster.viewers]
    names = [p.name for p in out]
    if len(set(names)) != len(names):
        raise ValueError(f"principal names collide: {names}")
    return out


# ---------------------------------------------------------------------------------------- ACL
def _rule(
    rid: str, flows: Sequence[str], messages: Sequence[str], keys: Sequence[str]
) -> dict[str, Any]:
    return {
        "id": rid,
        "permission": "allow",
        "flows": list(flows),
        "messages": list(messages),
        "key_exprs": list(keys),
    }


_Grant = tuple[str, list[str], list[str], list[str]]  # (name, flows, messages, key expressions)


def _serve(keys: list[str]) -> list[_Grant]:
    """Answer queries on ``keys``."""
    return [
        ("declare-queryable", ["ingress"], _QRY, keys),
        ("receive-query", ["egress"], ["query"], keys),
        ("send-reply", ["ingress"], ["reply"], keys),
    ]


def _ask(keys: list[str]) -> list[_Grant]:
    """Query ``keys`` and get the replies."""
    return [
        ("send-query", ["ingress"], ["query"], keys),
        ("receive-reply", ["egress"], ["reply"], keys),
    ]


def _listen(keys: list[str]) -> list[_Grant]:
    return [
        ("declare-subscriber", ["ingress"], _SUB, keys),
        ("receive-put", ["egress"], _PUT, keys),
    ]


def _token(key: str) -> _Grant:
    return ("liveliness-token", ["ingress"], ["liveliness_token"], [key])


def _see_subs(F: str) -> _Grant:
    return ("see-subscribers", ["egress"], _SUB, [f"{F}/**"])


def _see_qbls(F: str) -> _Grant:
    return ("see-queryables", ["egress"], _QRY, [f"{F}/**"])


def _watch_alive(F: str) -> list[_Grant]:
    return [
        (
            "watch-alive",
            ["ingress"],
            ["liveliness_query", "declare_liveliness_subscriber"],
            [f"{F}/alive/**"],
        ),
        ("see-alive", ["egress"], ["liveliness_token", "reply"], [f"{F}/alive/**"]),
    ]


# One function per role: F is the field's key prefix, R the principal's robot's (or "").
def _sim_grants(F: str, R: str, robot: str | None) -> list[_Grant]:
    sensors = [f"{F}/robot/*/{k}" for k in ("ir", "gps", "imu", "pose", "goal")]
    return [
        ("publish", ["ingress"], _PUT, [*sensors, f"{F}/clock", f"{F}/truth", f"{F}/contacts"]),
        _see_subs(F),
        *_listen([f"{F}/robot/*/cmd/wheels"]),
        *_serve([f"{F}/scenario", f"{F}/robot/*/state", f"{F}/log/contacts", f"{F}/log/truth"]),
        _token(f"{F}/alive/sim/*"),
        *_watch_alive(F),
    ]


def _nav_grants(F: str, R: str, robot: str | None) -> list[_Grant]:
    return [
        ("publish", ["ingress"], _PUT, [f"{R}/cmd/**", f"{R}/nav/**"]),
        _see_subs(F),
        # every robot's pose: its own, and its peers' (services.peers)
        *_listen([f"{R}/ir", f"{F}/robot/*/pose", f"{R}/goal", f"{R}/imu", f"{F}/clock"]),
        *_ask([f"{F}/scenario"]),
        _see_qbls(F),
        *_serve([f"{R}/state"]),
        _token(f"{F}/alive/nav/{robot}"),
        # is another nav serving this robot already? (it will not start then)
        ("ask-own-alive", ["ingress"], ["liveliness_query"], [f"{F}/alive/nav/{robot}"]),
        ("see-own-alive", ["egress"], ["liveliness_token", "reply"], [f"{F}/alive/nav/{robot}"]),
    ]


def _robot_grants(F: str, R: str, robot: str | None) -> list[_Grant]:
    return [
        ("publish", ["ingress"], _PUT, [f"{R}/{k}" for k in ("ir", "gps", "imu", "pose")]),
        _see_subs(F),
        *_listen([f"{R}/cmd/wheels"]),
        *_serve([f"{R}/state"]),
        _token(f"{F}/alive/robot/{robot}"),
    ]


def _localize_grants(F: str, R: str, robot: str | None) -> list[_Grant]:
    return [
        ("publish", ["ingress"], _PUT, [f"{R}/pose"]),
        _see_subs(F),
        *_listen([f"{R}/gps", f"{R}/imu", f"{R}/cmd/wheels"]),
        *_serve([f"{R}/state"]),
        _token(f"{F}/alive/localize/{robot}"),
    ]


def _referee_grants(F: str, R: str, robot: str | None) -> list[_Grant]:
    return [
        ("publish", ["ingress"], _PUT, [f"{F}/referee/**"]),
        _see_subs(F),
        *_listen([f"{F}/truth", f"{F}/contacts", f"{F}/clock"]),
        *_ask([f"{F}/log/**"]),
        _see_qbls(F),
        *_serve([f"{F}/referee/**"]),
        _token(f"{F}/alive/referee/*"),
    ]


def _viewer_grants(F: str, R: str, robot: str | None) -> list[_Grant]:
    return [*_listen([f"{F}/**"]), *_ask([f"{F}/**"]), _see_qbls(F), *_watch_alive(F)]


def _recorder_grants(F: str, R: str, robot: str | None) -> list[_Grant]:
    return [*_viewer_grants(F, R, robot), _token(f"{F}/alive/recorder/*")]


_ROLE_GRANTS = {
    "sim": _sim_grants,
    "nav": _nav_grants,
    "robot": _robot_grants,
    "localize": _localize_grants,
    "referee": _referee_grants,
    "viewer": _viewer_grants,
    "recorder": _recorder_grants,
}


def _grants(p: Principal, fld: str) -> list[_Grant]:
    """(name, flows, messages, key expressions) allowed to ``p``; everything else is denied.

    Directions are the router's: *ingress* is what the principal sends, *egress* what the router
    forwards to it.  Publishers may see every subscriber declaration of the field (egress
    ``declare_subscriber``): that is what makes a publisher's matching status true and lets a
    client send at all; it reveals who listens, never data.
    """
    if p.role not in _ROLE_GRANTS:
        raise ValueError(f"unknown role {p.role!r}")
    F = f"soccer/{fld}"
    R = f"{F}/robot/{p.robot}" if p.robot else ""
    return _ROLE_GRANTS[p.role](F, R, p.robot)


def acl(roster: Roster) -> dict[str, Any]:
    """The router's ``access_control`` section: default deny, one policy per principal."""
    rules: list[dict[str, Any]] = []
    subjects: list[dict[str, Any]] = []
    policies: list[dict[str, Any]] = []
    for p in principals(roster):
        ids = []
        for name, flows, messages, keys in _grants(p, roster.field):
            rid = f"{p.name}/{name}"
            rules.append(_rule(rid, flows, messages, keys))
            ids.append(rid)
        # both must match: the certificate's CN (mTLS) and the user name (usrpwd)
        subjects.append({"id": p.name, "cert_common_names": [p.name], "usernames": [p.name]})
        policies.append({"id": p.name, "rules": ids, "subjects": [p.name]})
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }


# -------------------------------------------------------------------------------- credentials
def _openssl(*args: str, cwd: Path) -> None:
    exe = shutil.which("openssl")
    if exe is None:
        raise RuntimeError("openssl is not installed (needed to create the field's certificates)")
    res = subprocess.run(
        [exe, *args], cwd=cwd, capture_output=True, text=True, stdin=subprocess.DEVNULL
    )
    if res.returncode != 0:
        raise RuntimeError(f"openssl {args[0]} failed: {res.stderr.strip()[-500:]}")


def _write_secret(path: Path, text: str) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, _SECRET_MODE)
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.chmod(path, _SECRET_MODE)


def _new_key(path: Path, cwd: Path) -> None:
    _openssl(
        "genpkey", "-algorithm", "EC", "-pkeyopt", "ec_paramgen_curve:P-256",
        "-out", str(path), cwd=cwd,
    )  # fmt: skip
    os.chmod(path, _SECRET_MODE)


def _make_ca(d: Path) -> None:
    _new_key(d / "ca.key", d)
    _openssl(
        "req", "-x509", "-new", "-key", "ca.key", "-sha256", "-days", str(CERT_DAYS),
        "-subj", "/CN=pfoa-soccer field CA", "-out", "ca.crt",
        "-addext", "basicConstraints=critical,CA:TRUE",
        "-addext", "keyUsage=critical,keyCertSign,cRLSign",
        cwd=d,
    )  # fmt: skip


def _san(host: str) -> str:
    try:
        ipaddress.ip_address(host)
    except ValueError:
        return f"DNS:{host}"
    return f"IP:{host}"


def _make_cert(d: Path, name: str, *, server_hosts: Sequence[str] = ()) -> None:
    """Key and CA-signed certificate ``name.key``/``name.crt`` with CN = ``name``."""
    _new_key(d / f"{name}.key", d)
    usage = "serverAuth,clientAuth" if server_hosts else "clientAuth"
    san = ",".join(_san(h) for h in server_hosts) if server_hosts else f"DNS:{name}"
    with tempfile.TemporaryDirectory(dir=d) as tmp:
        ext = Path(tmp) / "ext.cnf"
        ext.write_text(
            "basicConstraints=critical,CA:FALSE\n"
            "keyUsage=critical,digitalSignature,keyEncipherment\n"
            f"extendedKeyUsage={usage}\nsubjectAltName={san}\n"
        )
        csr = Path(tmp) / "req.csr"
        _openssl("req", "-new", "-key", f"{name}.key", "-subj", f"/CN={name}", "-out", str(csr),
                 cwd=d)  # fmt: skip
        _openssl(
            "x509", "-req", "-in", str(csr), "-CA", "ca.crt", "-CAkey", "ca.key",
            "-set_serial", str(secrets.randbits(63)), "-days", str(CERT_DAYS), "-sha256",
            "-extfile", str(ext), "-out", f"{name}.crt",
            cwd=d,
        )  # fmt: skip


def _read_dictionary(path: Path) -> dict[str, str]:
    out: dict[str, str] = {}
    if path.is_file():
        for line in path.read_text().splitlines():
            user, sep, pw = line.partition(":")
            if sep and user:
                out[user] = pw
    return out


def _render(template: str, values: dict[str, Any]) -> str:
    """Replace each ``"@NAME@"`` (a quoted placeholder) in a JSON5 template by JSON of a value."""
    text = (TEMPLATE_DIR / template).read_text()

    def sub(m: re.Match[str]) -> str:
        key = m.group(1)
        if key not in values:
            raise KeyError(f"{template}: no value for placeholder @{key}@")
        return json.dumps(values[key])

    return re.sub(r'"@([A-Z_]+)@"', sub, text)


def make_credentials(out_dir: Path, roster: Roster, *, endpoint: str | None = None) -> Path:
    """Create or update the field's credentials and configs in ``out_dir``; return ``out_dir``.

    ``endpoint`` (default ``tls/<first host>:7447``) is what the rendered configs connect to and
    the router listens on; ``pfoa-soccer`` overrides it with ``--connect``/``--listen``.
    """
    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    os.chmod(d, 0o700)
    endpoint = endpoint or f"tls/{roster.hosts[0]}:7447"
    if not endpoint.startswith("tls/"):
        raise ValueError(f"the secure profile listens on TLS only: {endpoint!r}")
    old_roster = _load_roster(d)
    if not (d / "ca.crt").is_file() or not (d / "ca.key").is_file():
        for stale in d.glob("*.crt"):
            stale.unlink()  # signed by a CA that is gone
        _make_ca(d)
    if old_roster is None or old_roster.hosts != roster.hosts or not (d / "router.crt").is_file():
        _make_cert(d, "router", server_hosts=roster.hosts)
    users = _read_dictionary(d / DICTIONARY_FILE)
    wanted = principals(roster)
    names = {p.name for p in wanted}
    for p in wanted:
        if not (d / f"{p.name}.crt").is_file() or not (d / f"{p.name}.key").is_file():
            _make_cert(d, p.name)
        users.setdefault(p.name, secrets.token_urlsafe(24))
    # principals no longer on the roster lose their password, certificate and config
    for gone in set(users) - names:
        del users[gone]
        for suffix in (".crt", ".key", ".json5"):
            (d / f"{gone}{suffix}").unlink(missing_ok=True)
    _write_secret(d / DICTIONARY_FILE, "".join(f"{u}:{users[u]}\n" for u in sorted(users)))
    ca = str((d / "ca.crt").resolve())
    router = _render(
        "router.json5",
        {
            "LISTEN": [endpoint],
            "CA": ca,
            "CERT": str((d / "router.crt").resolve()),
            "KEY": str((d / "router.key").resolve()),
            "DICTIONARY": str((d / DICTIONARY_FILE).resolve()),
            "ACL": acl(roster),
        },
    )
    (d / "router.json5").write_text(router)
    for p in wanted:
        text = _render(
            p.template,
            {
                "CONNECT": [endpoint],
                "CA": ca,
                "CERT": str((d / f"{p.name}.crt").resolve()),
                "KEY": str((d / f"{p.name}.key").resolve()),
                "USER": p.name,
                "PASSWORD": users[p.name],
            },
        )
        _write_secret(d / f"{p.name}.json5", text)
    (d / ROSTER_FILE).write_text(json.dumps(roster.to_json(), indent=2) + "\n")
    return d


def _load_roster(d: Path) -> Roster | None:
    path = d / ROSTER_FILE
    if not path.is_file():
        return None
    return Roster.from_json(json.loads(path.read_text()))


@dataclass(frozen=True)
class SecureProfile:
    """A credentials directory made by :func:`make_credentials`: where each config is."""

    dir: Path
    roster: Roster
    zenoh_mode: str = "client"  # services go through the router, where the ACL is enforced
    extra: dict[str, str] = field(default_factory=dict)

    @property
    def router_config(self) -> Path:
        return self.dir / "router.json5"

    def config(self, principal: str) -> Path:
        path = self.dir / f"{principal}.json5"
        if not path.is_file():
            raise FileNotFoundError(f"no credentials for {principal!r} in {self.dir}")
        return path

    def nav(self, robot: str) -> Path:
        return self.config(f"nav-{robot}")

    @property
    def sim(self) -> Path:
        return self.config("sim")

    @property
    def referee(self) -> Path:
        return self.config("referee")

    @property
    def viewer(self) -> Path:
        return self.config(self.roster.viewers[0])

    def secrets(self) -> list[str]:
        """Every password in the profile (tests check that none reaches a log)."""
        return list(_read_dictionary(self.dir / DICTIONARY_FILE).values())


def load_profile(d: Path) -> SecureProfile:
    roster = _load_roster(Path(d))
    if roster is None:
        raise FileNotFoundError(f"{d} holds no credentials (run deploy/secure/make-credentials.sh)")
    return SecureProfile(Path(d), roster)


def _complete(d: Path, roster: Roster) -> bool:
    """Whether ``d`` holds the router's config and every principal's (a profile made before a
    role was added, such as the recorder, is extended by :func:`make_credentials`)."""
    wanted = ["router", *(p.name for p in principals(roster))]
    return all((d / f"{name}.json5").is_file() for name in wanted)


def ensure_credentials(d: Path, robots: Iterable[str], field_name: str = "field0") -> SecureProfile:
    """The profile in ``d``, created or extended so that every robot in ``robots`` is on it."""
    robots = tuple(robots)
    roster = _load_roster(Path(d))
    if roster is not None and roster.field != field_name:
        raise ValueError(f"{d} is for field {roster.field!r}, not {field_name!r}")
    if roster is None:
        roster = Roster(robots, field_name)
    elif set(robots) <= set(roster.robots) and _complete(Path(d), roster):
        return SecureProfile(Path(d), roster)
    else:
        roster = roster.extended(robots)
    make_credentials(Path(d), roster)
    return SecureProfile(Path(d), roster)


# -------------------------------------------------------------------------------- command line
def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m services.secure",
        description="Create or update the secure profile's CA, certificates, passwords, "
        "per-principal Zenoh configs and the router's ACL for a roster of robots.",
    )
    ap.add_argument("--robots", required=True, help="comma-separated robot ids, e.g. b1,y1")
    ap.add_argument("--field", default="field0")
    ap.add_argument("--viewers", default="viewer", help="comma-separated viewer names")
    ap.add_argument(
        "--host",
        action="append",
        default=None,
        help="router host name or address for its certificate (repeatable; "
        "default 127.0.0.1 and localhost)",
    )
    ap.add_argument("--endpoint", default=None, help="router endpoint, default tls/<host>:7447")
    ap.add_argument("--out", type=Path, default=DEFAULT_DIR, help=f"default {DEFAULT_DIR}")
    args = ap.parse_args(argv)
    try:
        roster = Roster(
            robots=tuple(r.strip() for r in args.robots.split(",") if r.strip()),
            field=args.field,
            viewers=tuple(v.strip() for v in args.viewers.split(",") if v.strip()),
            hosts=tuple(args.host) if args.host else ("127.0.0.1", "localhost"),
        )
        d = make_credentials(args.out, roster, endpoint=args.endpoint)
    except (ValueError, RuntimeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"secure profile for field {roster.field}, robots {', '.join(roster.robots)}: {d}")
    print(f"  router:  pfoa-soccer router --config {d / 'router.json5'}")
    print(f"  a robot: --config {d}/robot-<id>.json5 (keys and passwords: mode 0600, never commit)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
