"""The key space (docs/messages.md): key builders and a parser.

Every key starts ``soccer/{field}/``; ``{field}`` and robot ``{id}`` match ``[a-z0-9_-]+``.
Robot keys are ``soccer/{field}/robot/{id}/<suffix>``; field keys ``soccer/{field}/<suffix>``.
"""

from __future__ import annotations

import re
from typing import Final

__all__ = [
    "DEFAULT_FIELD",
    "FIELD_KINDS",
    "ID_PATTERN",
    "KINDS_WITH_KEYS",
    "ROBOT_KINDS",
    "alive_key",
    "field_key",
    "is_valid_id",
    "key_for",
    "parse",
    "robot_key",
    "robot_pattern",
]

DEFAULT_FIELD: Final = "field0"
ID_PATTERN: Final = "[a-z0-9_-]+"
_ID_RE: Final = re.compile(r"[a-z0-9_-]+")
_MAX_ID_LEN: Final = 64

#: kind → key suffix after ``soccer/{field}/robot/{id}/``
ROBOT_KINDS: Final[dict[str, str]] = {
    "ir": "ir",
    "gps": "gps",
    "imu": "imu",
    "pose": "pose",
    "goal": "goal",
    "wheels": "cmd/wheels",
    "nav_status": "nav/status",
    "robot_state": "state",
}

#: kind → key suffix after ``soccer/{field}/``
FIELD_KINDS: Final[dict[str, str]] = {
    "clock": "clock",
    "truth": "truth",
    "contacts": "contacts",
    "referee_event": "referee/events",
    "referee_score": "referee/score",
    "scenario": "scenario",
    "contacts_log": "log/contacts",
    "truth_log": "log/truth",
    "events_log": "log/events",
}

KINDS_WITH_KEYS: Final = frozenset(ROBOT_KINDS) | frozenset(FIELD_KINDS)

_ROBOT_SUFFIX: Final = {v: k for k, v in ROBOT_KINDS.items()}
_FIELD_SUFFIX: Final = {v: k for k, v in FIELD_KINDS.items()}


def is_valid_id(name: str) -> bool:
    """True when ``name`` is a valid field, robot or service name (``[a-z0-9_-]+``, ≤ 64)."""
    return isinstance(name, str) and len(name) <= _MAX_ID_LEN and _ID_RE.fullmatch(name) is not None


def _check(what: str, name: str) -> str:
    if not is_valid_id(name):
        raise ValueError(f"{what} {name!r} does not match {ID_PATTERN} (max {_MAX_ID_LEN} chars)")
    return name


def _robot_suffix(kind: str) -> str:
    try:
        return ROBOT_KINDS[kind]
    except KeyError:
        raise ValueError(f"{kind!r} is not a robot kind ({', '.join(ROBOT_KINDS)})") from None


def robot_key(field: str, id: str, kind: str) -> str:
    """``robot_key("field0", "b1", "ir")`` → ``"soccer/field0/robot/b1/ir"``."""
    suffix = _robot_suffix(kind)
    return f"soccer/{_check('field', field)}/robot/{_check('robot id', id)}/{suffix}"


def robot_pattern(field: str, kind: str) -> str:
    """Key expression matching ``kind`` for every robot: ``soccer/{field}/robot/*/<suffix>``."""
    return f"soccer/{_check('field', field)}/robot/*/{_robot_suffix(kind)}"


def field_key(field: str, kind: str) -> str:
    """``field_key("field0", "clock")`` → ``"soccer/field0/clock"``."""
    try:
        suffix = FIELD_KINDS[kind]
    except KeyError:
        raise ValueError(f"{kind!r} is not a field kind ({', '.join(FIELD_KINDS)})") from None
    return f"soccer/{_check('field', field)}/{suffix}"


def key_for(kind: str, field: str = DEFAULT_FIELD, robot: str | None = None) -> str:
    """The key of ``kind``: a robot key when ``kind`` is a robot kind (``robot`` required)."""
    if kind in ROBOT_KINDS:
        if robot is None:
            raise ValueError(f"{kind!r} is a robot kind: give a robot id")
        return robot_key(field, robot, kind)
    if robot is not None:
        raise ValueError(f"{kind!r} is a field kind: it takes no robot id")
    return field_key(field, kind)


def alive_key(field: str, service: str, id: str) -> str:
    """Liveliness token key ``soccer/{field}/alive/{service}/{id}`` (carries no payload)."""
    return f"soccer/{_check('field', field)}/alive/{_check('service', service)}/{_check('id', id)}"


def parse(key: object) -> tuple[str, str | None, str]:
    """``parse("soccer/field0/robot/b1/cmd/wheels")`` → ``("field0", "b1", "wheels")``.

    Field keys give ``(field, None, kind)``.  ``key`` may be a ``zenoh.KeyExpr`` or a selector
    (``?parameters`` are ignored).  Raises ``ValueError`` for keys outside the message key space
    (wildcards, liveliness keys, unknown suffixes, bad names).
    """
    s = str(key)
    q = s.find("?")
    if q >= 0:
        s = s[:q]
    parts = s.split("/")
    n = len(parts)
    if n < 3 or parts[0] != "soccer" or not is_valid_id(parts[1]):
        raise ValueError(f"{s!r} is not a soccer/{{field}}/... key")
    field = parts[1]
    if parts[2] == "robot":
        if n < 5 or not is_valid_id(parts[3]):
            raise ValueError(f"{s!r}: expected soccer/{{field}}/robot/{{id}}/<kind>")
        kind = _ROBOT_SUFFIX.get("/".join(parts[4:]))
        if kind is None:
            raise ValueError(f"{s!r}: unknown robot key suffix")
        return field, parts[3], kind
    kind = _FIELD_SUFFIX.get("/".join(parts[2:]))
    if kind is None:
        raise ValueError(f"{s!r}: unknown field key suffix")
    return field, None, kind
