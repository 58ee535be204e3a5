"""The msgpack codec with validation, compiled from the JSON Schema documents in ``schemas/json``.

Each ``schemas/json/<kind>.json`` (JSON Schema draft 2020-12) is the source of truth; at import
every document is compiled into a validator function (closures, no interpretation per message).
Only the subset of JSON Schema used by the documents is supported, and a document using any
other keyword fails to compile — so a document can never be silently under-enforced:

- ``type`` (a name or a list of names), ``enum``, ``const``, ``$ref`` (local ``#/$defs/...``),
  ``anyOf``;
- numbers: ``minimum``, ``maximum``, ``exclusiveMinimum``, ``exclusiveMaximum``;
- strings: ``minLength``, ``maxLength``, ``pattern`` (``re.search``, as JSON Schema says);
- arrays: ``items``, ``minItems``, ``maxItems``;
- objects: ``properties``, ``required``, ``additionalProperties`` (bool or schema),
  ``propertyNames``, ``minProperties``, ``maxProperties``;
- annotations (ignored): ``$schema``, ``$id``, ``$defs``, ``$comment``, ``title``,
  ``description``, ``default``, ``examples``, ``x-kind``, ``x-key``;
- extensions: ``x-allowInf`` (number: ±inf accepted, still subject to the bounds — JSON has no
  infinity), ``x-maxPayloadBytes`` (document root: payload size limit).

Deliberate differences from plain JSON Schema, because msgpack is not JSON:
NaN is never a valid number; ±inf only with ``x-allowInf``; ``integer`` means a msgpack integer
(``3.0`` is not an integer); ``bool`` is neither an integer nor a number; map keys must be
strings.  On encode, numpy scalars and arrays are accepted wherever numbers / arrays are.
"""

from __future__ import annotations

import json
import math
import re
import sys
from collections.abc import Callable, Mapping
from importlib import resources
from typing import Any, Final

import msgpack
import numpy as np

from . import keys as _keys

__all__ = [
    "DEFAULT_MAX_PAYLOAD_BYTES",
    "ENCODING",
    "KINDS",
    "KIND_ALIASES",
    "MSGPACK_ENCODING",
    "SCHEMA_VERSION",
    "SchemaError",
    "decode",
    "drop_reason",
    "encode",
    "kind_for_key",
    "max_payload_bytes",
    "schema",
    "validate",
]

SCHEMA_VERSION: Final = 1
#: The Zenoh encoding of every payload (``zenoh.Encoding(ENCODING)``).
ENCODING: Final = "application/msgpack"
MSGPACK_ENCODING: Final = ENCODING
DEFAULT_MAX_PAYLOAD_BYTES: Final = 65536

_INF: Final = math.inf
_NINF: Final = -math.inf


class SchemaError(ValueError):
    """A message that does not match its schema (or is not a message at all).

    ``field``: dotted path of the offending value (``"ranges_m[3]"``, ``"robots[0].x_m"``,
    ``"dropped.some_reason"``); ``""`` for the payload as a whole.
    ``reason``: short and stable for a given check (no values in it: fit for counting drops).
    ``code``: one of ``type``, ``missing``, ``unknown_field``, ``range``, ``non_finite``,
    ``length``, ``enum``, ``pattern``, ``version``, ``too_large``, ``malformed``,
    ``unknown_kind``, ``unknown_key``.
    ``pattern``: ``field`` in the schema's own vocabulary — array indices as ``[]``, map keys
    the schema does not name as ``*`` (``"ranges_m[]"``, ``"dropped.*"``): it never carries text
    of the message, so it is what drops are counted under (:func:`drop_reason`).
    """

    def __init__(
        self,
        field: str,
        reason: str,
        code: str = "invalid",
        value: Any = None,
        pattern: str | None = None,
    ) -> None:
        self.field = field
        self.reason = reason
        self.code = code
        self.value = value
        self.pattern = _INDEX.sub("[]", field) if pattern is None else pattern
        where = field or "<payload>"
        shown = "" if value is None else f" (got {_short_repr(value)})"
        super().__init__(f"{where}: {reason}{shown}")

    def __reduce__(self) -> tuple[Any, ...]:
        return (SchemaError, (self.field, self.reason, self.code, self.value, self.pattern))


_INDEX: Final = re.compile(r"\[\d+\]")
#: The codes of :class:`SchemaError` (anything else counts as ``invalid``).
ERROR_CODES: Final = frozenset(
    {
        "type",
        "missing",
        "unknown_field",
        "range",
        "non_finite",
        "length",
        "enum",
        "pattern",
        "version",
        "too_large",
        "malformed",
        "unknown_kind",
        "unknown_key",
        "invalid",
    }
)
_KEY_SHOWN: Final = 40  # characters of a map key the schema does not name, in ``field``


def drop_reason(kind: str, exc: SchemaError) -> str:
    """``"<kind>: <pattern>: <code>"``, what a service counts a dropped ``kind`` payload under.

    Built from the schema's vocabulary only (kind, field pattern, error code): a sender cannot
    put its own text in it, and the set of reasons a kind can produce is finite.
    """
    k = kind if kind in _REGISTRY else "unknown"
    code = exc.code if exc.code in ERROR_CODES else "invalid"
    return f"{k}: {exc.pattern or '<payload>'}: {code}"


def _short_repr(value: Any) -> str:
    if isinstance(value, (list, tuple, dict)):
        return f"<{type(value).__name__} of {len(value)}>"
    if isinstance(value, (str, bytes)) and len(value) > 60:
        value = value[:60]
    try:
        r = repr(value)
    except Exception:
        r = f"<{type(value).__name__}>"
    return r if len(r) <= 60 else r[:57] + "..."


class _CheckError(Exception):
    """Internal: raised by validators; containers add their path segment on the way up."""

    __slots__ = ("code", "path", "reason", "value")

    def __init__(self, code: str, reason: str, value: Any = None) -> None:
        self.code = code
        self.reason = reason
        self.value = value
        self.path: list[str | int | _AnyKey] = []

    def to_error(self) -> SchemaError:
        out, pat = "", ""
        for seg in reversed(self.path):
            if isinstance(seg, int):
                out += f"[{seg}]"
                pat += "[]"
                continue
            if isinstance(seg, _AnyKey):
                name, shown = "*", seg.shown
            else:
                name = shown = seg
            out += f".{shown}" if out else shown
            pat += f".{name}" if pat else name
        return SchemaError(out, self.reason, self.code, self.value, pat)


class _AnyKey:
    """A path segment that is a map key the schema does not name (the message's own text)."""

    __slots__ = ("shown",)

    def __init__(self, key: Any) -> None:
        text = key if isinstance(key, str) else repr(key)
        self.shown = text if len(text) <= _KEY_SHOWN else text[: _KEY_SHOWN - 1] + "…"


Validator = Callable[[Any], None]
#: A number check's fast path: ``(lo, hi, floats_ok)`` — a value of type ``int`` (or ``float``,
#: when ``floats_ok``) with ``lo <= x <= hi`` passes the check (NaN fails every comparison).  A
#: sufficient condition only: anything else goes through the check itself, which accepts or
#: raises as before (numpy scalars, bools, out-of-range or non-finite values, huge ints).
_Fast = tuple[float, float, bool]

_ANNOTATIONS: Final = frozenset(
    {
        "$schema",
        "$id",
        "$defs",
        "$comment",
        "title",
        "description",
        "default",
        "examples",
        "x-kind",
        "x-key",
        "x-maxPayloadBytes",
    }
)
_KEYWORDS: Final = frozenset(
    {
        "type",
        "enum",
        "const",
        "$ref",
        "anyOf",
        "minimum",
        "maximum",
        "exclusiveMinimum",
        "exclusiveMaximum",
        "x-allowInf",
        "minLength",
        "maxLength",
        "pattern",
        "items",
        "minItems",
        "maxItems",
        "properties",
        "required",
        "additionalProperties",
        "propertyNames",
        "minProperties",
        "maxProperties",
    }
)
SUPPORTED_KEYWORDS: Final = _KEYWORDS | _ANNOTATIONS
_TYPES: Final = ("null", "boolean", "integer", "number", "string", "array", "object")


# --------------------------------------------------------------------------- type predicates


def _is_null(x: Any) -> bool:
    return x is None


def _is_bool(x: Any) -> bool:
    t = type(x)
    return t is bool or t is np.bool_


def _is_int(x: Any) -> bool:
    t = type(x)
    return t is int or (t is not bool and isinstance(x, (int, np.integer)))


def _is_number(x: Any) -> bool:
    t = type(x)
    if t is float or t is int:
        return True
    return t is not bool and isinstance(x, (int, float, np.integer, np.floating))


def _is_str(x: Any) -> bool:
    return isinstance(x, str)


def _is_array(x: Any) -> bool:
    return isinstance(x, (list, tuple, np.ndarray))


def _is_object(x: Any) -> bool:
    return isinstance(x, Mapping)


_PREDICATES: Final[dict[str, Callable[[Any], bool]]] = {
    "null": _is_null,
    "boolean": _is_bool,
    "integer": _is_int,
    "number": _is_number,
    "string": _is_str,
    "array": _is_array,
    "object": _is_object,
}


# --------------------------------------------------------------------------- compiler


class _Compiler:
    """Compiles one schema document; ``fast_paths=False`` compiles it without the number
    checks' fast paths (_Fast): the reference the tests hold the fast paths to."""

    def __init__(self, root: Mapping[str, Any], name: str, *, fast_paths: bool = True) -> None:
        self.root = root
        self.name = name
        self.refs: dict[str, Validator] = {}
        self.fast_paths = fast_paths
        self.fast: dict[Validator, _Fast] = {}  # number checks → their fast path

    def err(self, where: str, msg: str) -> ValueError:
        return ValueError(f"schema {self.name}: {where}: {msg}")

    def compile(self, s: Any, where: str = "#") -> Validator:
        if not isinstance(s, Mapping):
            raise self.err(where, "a schema must be an object")
        unknown = set(s) - SUPPORTED_KEYWORDS
        if unknown:
            raise self.err(where, f"unsupported keywords {sorted(unknown)}")
        if "$ref" in s:
            if set(s) - _ANNOTATIONS - {"$ref"}:
                raise self.err(where, "$ref must stand alone")
            return self.ref(s["$ref"], where)
        checks: list[Validator] = []
        if "anyOf" in s:
            checks.append(self.any_of(s["anyOf"], where))
        if "const" in s:
            checks.append(self.enum([s["const"]], where, "const"))
        if "enum" in s:
            checks.append(self.enum(s["enum"], where, "enum"))
        if "type" in s:
            typed = self.typed(s, where)
        else:
            if set(s) & (_KEYWORDS - {"anyOf", "const", "enum"}):
                raise self.err(where, "type-specific keywords need a 'type'")
            typed = None
        # type first: a wrong type reports "type", not "enum"
        if typed is not None:
            checks.insert(0, typed)
        if not checks:
            return _accept_any
        if len(checks) == 1:
            return checks[0]
        return _all_of(tuple(checks))

    def ref(self, ref: Any, where: str) -> Validator:
        if not isinstance(ref, str) or not ref.startswith("#/$defs/"):
            raise self.err(where, f"only local '#/$defs/<name>' refs are supported, not {ref!r}")
        name = ref[len("#/$defs/") :]
        defs = self.root.get("$defs", {})
        if name not in defs:
            raise self.err(where, f"unresolved $ref {ref!r}")
        if name not in self.refs:
            cell: list[Validator] = []
            self.refs[name] = lambda x: cell[0](x)  # late binding (allows recursion)
            cell.append(self.compile(defs[name], ref))
            self.refs[name] = cell[0]
        return self.refs[name]

    def any_of(self, subs: Any, where: str) -> Validator:
        if not isinstance(subs, list) or not subs:
            raise self.err(where, "anyOf must be a non-empty list")
        vs = tuple(self.compile(x, f"{where}/anyOf/{i}") for i, x in enumerate(subs))

        def check_any(x: Any) -> None:
            first: _CheckError | None = None
            for v in vs:
                try:
                    v(x)
                    return
                except _CheckError as e:
                    if first is None:
                        first = e
            assert first is not None
            raise first

        return check_any

    def enum(self, values: Any, where: str, word: str) -> Validator:
        if not isinstance(values, list) or not values:
            raise self.err(where, f"{word} must be a non-empty list")
        if all(isinstance(v, str) for v in values):
            allowed = frozenset(values)
            reason = (
                f"must be {values[0]!r}"
                if len(values) == 1
                else "must be one of " + "|".join(str(v) for v in values)
            )

            def check_str_enum(x: Any) -> None:
                if not (isinstance(x, str) and x in allowed):
                    raise _CheckError("enum", reason, x)

            return check_str_enum
        pairs = tuple((type(v), v) for v in values)
        reason = f"must be {values[0]!r}" if len(values) == 1 else f"must be one of {values!r}"

        def check_enum(x: Any) -> None:
            t = type(x)
            for tv, v in pairs:
                if t is tv and x == v:
                    return
            raise _CheckError("enum", reason, x)

        return check_enum

    def typed(self, s: Mapping[str, Any], where: str) -> Validator:
        t = s["type"]
        names = [t] if isinstance(t, str) else t
        if (
            not isinstance(names, list)
            or not names
            or any(n not in _TYPES for n in names)
            or len(set(names)) != len(names)
        ):
            raise self.err(where, f"bad type {t!r}")
        allowed_kw: dict[str, set[str]] = {"null": set(), "boolean": set()}
        # a union dispatches on the predicates; each branch still checks its own type
        per_type: list[tuple[Callable[[Any], bool], Validator]] = []
        used: set[str] = set()
        for n in names:
            if n in ("number", "integer"):
                v, kw = self.number(s, where, integer=(n == "integer"))
            elif n == "string":
                v, kw = self.string(s, where)
            elif n == "array":
                v, kw = self.array(s, where)
            elif n == "object":
                v, kw = self.object(s, where)
            else:
                kw = allowed_kw[n]
                v = _check_bool if n == "boolean" else _check_null
            used |= kw
            per_type.append((_PREDICATES[n], v))
        stray = set(s) & (_KEYWORDS - {"type", "enum", "const", "anyOf"}) - used
        if stray:
            raise self.err(where, f"keywords {sorted(stray)} do not apply to type {t!r}")
        if len(per_type) == 1:
            return per_type[0][1]
        reason = "must be " + " or ".join(names)
        entries = tuple(per_type)

        def check_union(x: Any) -> None:
            for pred, v in entries:
                if pred(x):
                    v(x)
                    return
            raise _CheckError("type", reason, x)

        return check_union

    # ---- numbers
    def number(
        self, s: Mapping[str, Any], where: str, *, integer: bool
    ) -> tuple[Validator, set[str]]:
        kw = {"minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum"}
        if not integer:
            kw.add("x-allowInf")
        bounds: dict[str, float] = {}
        for k in ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum"):
            if k in s:
                b = s[k]
                if isinstance(b, bool) or not isinstance(b, (int, float)) or not math.isfinite(b):
                    raise self.err(where, f"{k} must be a finite number")
                bounds[k] = b
        allow_inf = bool(s.get("x-allowInf", False)) if not integer else False
        if "x-allowInf" in s and not isinstance(s["x-allowInf"], bool):
            raise self.err(where, "x-allowInf must be a boolean")
        lo = bounds.get("minimum")
        hi = bounds.get("maximum")
        xlo = bounds.get("exclusiveMinimum")
        xhi = bounds.get("exclusiveMaximum")
        r_lo = f"must be ≥ {lo:g}" if lo is not None else ""
        r_hi = f"must be ≤ {hi:g}" if hi is not None else ""
        r_xlo = f"must be > {xlo:g}" if xlo is not None else ""
        r_xhi = f"must be < {xhi:g}" if xhi is not None else ""
        has_bounds = bool(bounds)

        def check_bounds(x: Any) -> None:
            if lo is not None and x < lo:
                raise _CheckError("range", r_lo, x)
            if hi is not None and x > hi:
                raise _CheckError("range", r_hi, x)
            if xlo is not None and x <= xlo:
                raise _CheckError("range", r_xlo, x)
            if xhi is not None and x >= xhi:
                raise _CheckError("range", r_xhi, x)

        if integer:

            def check_int(x: Any) -> None:
                if type(x) is not int:
                    if not _is_int(x):
                        raise _CheckError("type", "must be an integer", x)
                    x = int(x)
                if has_bounds:
                    check_bounds(x)

            if self.fast_paths:
                self.fast[check_int] = _fast_interval(lo, hi, xlo, xhi, unbounded=math.inf)
            return check_int, kw

        def check_num(x: Any) -> None:
            t = type(x)
            if t is float:
                if x != x:
                    raise _CheckError("non_finite", "must not be NaN", x)
                if not allow_inf and (x == _INF or x == _NINF):  # noqa: SIM109 (faster)
                    raise _CheckError("non_finite", "must be finite", x)
            elif t is not int:
                if not _is_number(x):
                    raise _CheckError("type", "must be a number", x)
                x = float(x) if isinstance(x, (float, np.floating)) else int(x)
                check_num(x)
                return
            if has_bounds:
                check_bounds(x)

        if self.fast_paths:
            limit = math.inf if allow_inf else sys.float_info.max  # ±inf only when allowed
            low, high, _ = _fast_interval(lo, hi, xlo, xhi, unbounded=limit)
            self.fast[check_num] = (low, high, True)
        return check_num, kw

    # ---- strings
    def string(self, s: Mapping[str, Any], where: str) -> tuple[Validator, set[str]]:
        kw = {"minLength", "maxLength", "pattern"}
        mn = self.nonneg(s, "minLength", where)
        mx = self.nonneg(s, "maxLength", where)
        rx = None
        if "pattern" in s:
            if not isinstance(s["pattern"], str):
                raise self.err(where, "pattern must be a string")
            try:
                rx = re.compile(s["pattern"])
            except re.error as e:
                raise self.err(where, f"bad pattern: {e}") from None
        r_pat = f"must match {s.get('pattern')}"
        r_mn = f"must be at least {mn} characters"
        r_mx = f"must be at most {mx} characters"

        def check_str(x: Any) -> None:
            if not isinstance(x, str):
                raise _CheckError("type", "must be a string", x)
            if mx is not None and len(x) > mx:
                raise _CheckError("length", r_mx, len(x))
            if mn is not None and len(x) < mn:
                raise _CheckError("length", r_mn, x)
            if rx is not None and rx.search(x) is None:
                raise _CheckError("pattern", r_pat, x)

        return check_str, kw

    def nonneg(self, s: Mapping[str, Any], k: str, where: str) -> int | None:
        if k not in s:
            return None
        v = s[k]
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise self.err(where, f"{k} must be a non-negative integer")
        return v

    # ---- arrays
    def array(self, s: Mapping[str, Any], where: str) -> tuple[Validator, set[str]]:
        kw = {"items", "minItems", "maxItems"}
        mn = self.nonneg(s, "minItems", where)
        mx = self.nonneg(s, "maxItems", where)
        item = self.compile(s["items"], f"{where}/items") if "items" in s else None
        fast = self.fast.get(item) if item is not None else None
        if mn is not None and mn == mx:
            r_len = f"must have {mn} items"
            r_mn = r_mx = r_len
        else:
            r_mn = f"must have at least {mn} items"
            r_mx = f"must have at most {mx} items"

        def check_array(x: Any) -> None:
            t = type(x)
            if t is not list and t is not tuple and not isinstance(x, (list, tuple)):
                if isinstance(x, np.ndarray):
                    if x.ndim != 1:
                        raise _CheckError("type", "must be a 1-D array", x.shape)
                    x = x.tolist()
                else:
                    raise _CheckError("type", "must be an array", x)
            n = len(x)
            if mx is not None and n > mx:
                raise _CheckError("length", r_mx, n)
            if mn is not None and n < mn:
                raise _CheckError("length", r_mn, n)
            if fast is not None and _all_fast(x, fast):
                return
            if item is not None:
                i = 0
                try:
                    for i, e in enumerate(x):  # noqa: B007 (i used in the handler)
                        item(e)
                except _CheckError as f:
                    f.path.append(i)
                    raise

        return check_array, kw

    # ---- objects
    def object(self, s: Mapping[str, Any], where: str) -> tuple[Validator, set[str]]:
        kw = {
            "properties",
            "required",
            "additionalProperties",
            "propertyNames",
            "minProperties",
            "maxProperties",
        }
        props_s = s.get("properties", {})
        if not isinstance(props_s, Mapping):
            raise self.err(where, "properties must be an object")
        props: dict[str, Validator] = {
            k: self.compile(v, f"{where}/properties/{k}") for k, v in props_s.items()
        }
        req = s.get("required", [])
        if (
            not isinstance(req, list)
            or not all(isinstance(r, str) for r in req)
            or len(set(req)) != len(req)
        ):
            raise self.err(where, "required must be a list of unique strings")
        required = tuple(req)
        addl_ok, addl, names = self.other_keys(s, where)
        mnp = self.nonneg(s, "minProperties", where)
        mxp = self.nonneg(s, "maxProperties", where)
        r_mxp = f"must have at most {mxp} entries"
        r_mnp = f"must have at least {mnp} entries"
        fast = {k: spec for k, v in props.items() if (spec := self.fast.get(v)) is not None}

        def check_object(x: Any) -> None:
            if type(x) is not dict and not isinstance(x, Mapping):
                raise _CheckError("type", "must be a map", x)
            if mxp is not None and len(x) > mxp:
                raise _CheckError("length", r_mxp, len(x))
            if mnp is not None and len(x) < mnp:
                raise _CheckError("length", r_mnp, len(x))
            for r in required:
                if r not in x:
                    f = _CheckError("missing", "required field missing")
                    f.path.append(r)
                    raise f
            for k, item in x.items():
                spec = fast.get(k)
                if spec is not None:
                    t = type(item)
                    if (t is int or (t is float and spec[2])) and spec[0] <= item <= spec[1]:
                        continue  # what v(item) would accept (_Fast)
                v = props.get(k)
                try:
                    if v is not None:
                        v(item)
                        continue
                    if type(k) is not str:
                        raise _CheckError("type", "map keys must be strings", k)
                    if names is not None:
                        try:
                            names(k)
                        except _CheckError as nf:
                            nf.reason = "key " + nf.reason
                            raise
                    if not addl_ok:
                        raise _CheckError("unknown_field", "unknown field")
                    if addl is not None:
                        addl(item)
                except _CheckError as f:
                    f.path.append(k if v is not None else _AnyKey(k))
                    raise

        return check_object, kw

    def other_keys(
        self, s: Mapping[str, Any], where: str
    ) -> tuple[bool, Validator | None, Validator | None]:
        """An object schema's keys not in its ``properties``: whether they are allowed, the
        check of their values (``additionalProperties``) and of their names
        (``propertyNames``)."""
        addl_s = s.get("additionalProperties", True)
        addl: Validator | None
        if isinstance(addl_s, bool):
            addl_ok = addl_s
            addl = None
        else:
            addl_ok = True
            addl = self.compile(addl_s, f"{where}/additionalProperties")
        names = (
            self.compile(s["propertyNames"], f"{where}/propertyNames")
            if "propertyNames" in s
            else None
        )
        return addl_ok, addl, names


def _fast_interval(
    lo: float | None, hi: float | None, xlo: float | None, xhi: float | None, *, unbounded: float
) -> _Fast:
    """The closed interval inside a number check's bounds (an exclusive bound as the next float
    inside it), ``±unbounded`` where there is none; ``floats_ok`` False (an integer check)."""
    low, high = -unbounded, unbounded
    if lo is not None:
        low = max(low, lo)
    if xlo is not None:
        low = max(low, math.nextafter(xlo, math.inf))
    if hi is not None:
        high = min(high, hi)
    if xhi is not None:
        high = min(high, math.nextafter(xhi, -math.inf))
    return (low, high, False)


def _all_fast(x: Any, fast: _Fast) -> bool:
    """Whether every item of the list ``x`` passes its number check's fast path (_Fast)."""
    lo, hi, floats_ok = fast
    for e in x:
        t = type(e)
        if not ((t is int or (t is float and floats_ok)) and lo <= e <= hi):
            return False
    return True


def _accept_any(x: Any) -> None:
    return None


def _check_bool(x: Any) -> None:
    if type(x) is not bool and not _is_bool(x):
        raise _CheckError("type", "must be a boolean", x)


def _check_null(x: Any) -> None:
    if x is not None:
        raise _CheckError("type", "must be nil", x)


def _all_of(checks: tuple[Validator, ...]) -> Validator:
    def check_all(x: Any) -> None:
        for c in checks:
            c(x)

    return check_all


# --------------------------------------------------------------------------- registry


class _Kind:
    __slots__ = ("check", "max_bytes", "name", "schema")

    def __init__(self, name: str, doc: Mapping[str, Any]) -> None:
        self.name = name
        self.schema = doc
        self.check = _Compiler(doc, name).compile(doc)
        mb = doc.get("x-maxPayloadBytes", DEFAULT_MAX_PAYLOAD_BYTES)
        if isinstance(mb, bool) or not isinstance(mb, int) or mb <= 0:
            raise ValueError(f"schema {name}: x-maxPayloadBytes must be a positive integer")
        self.max_bytes = mb


def _load() -> dict[str, _Kind]:
    out: dict[str, _Kind] = {}
    pkg = resources.files("schemas") / "json"
    for entry in sorted(pkg.iterdir(), key=lambda p: p.name):
        if not entry.name.endswith(".json"):
            continue
        name = entry.name[: -len(".json")]
        doc = json.loads(entry.read_text(encoding="utf-8"))
        if doc.get("x-kind") != name:
            raise ValueError(f"schema {entry.name}: x-kind must be {name!r}")
        out[name] = _Kind(name, doc)
    return out


_REGISTRY: Final = _load()
#: Every message kind, sorted.
KINDS: Final[tuple[str, ...]] = tuple(sorted(_REGISTRY))
#: Other accepted names of some kinds (alias → kind), e.g. the key suffix ``state``.
KIND_ALIASES: Final[dict[str, str]] = {
    "state": "robot_state",
    "log_contacts": "contacts_log",
    "log_truth": "truth_log",
    "log_events": "events_log",
}
for _alias, _target in KIND_ALIASES.items():
    _REGISTRY[_alias] = _REGISTRY[_target]


def _kind(kind: str) -> _Kind:
    try:
        return _REGISTRY[kind]
    except (KeyError, TypeError):
        raise SchemaError("", f"unknown message kind {kind!r}", "unknown_kind") from None


def schema(kind: str) -> dict[str, Any]:
    """The JSON Schema document of ``kind`` (a deep copy)."""
    return json.loads(json.dumps(_kind(kind).schema))  # type: ignore[no-any-return]


def max_payload_bytes(kind: str) -> int:
    """Largest accepted payload of ``kind``, in bytes."""
    return _kind(kind).max_bytes


def _check_version(msg: Mapping[str, Any]) -> None:
    if "v" not in msg:
        raise SchemaError("v", "required field missing", "missing")
    v = msg["v"]
    if type(v) is not int or v != SCHEMA_VERSION:
        raise SchemaError(
            "v", f"unsupported schema version (expected {SCHEMA_VERSION})", "version", v
        )


def validate(kind: str, msg: Any) -> None:
    """Check ``msg`` (with its ``"v"``) against the schema of ``kind``; raise ``SchemaError``."""
    k = _kind(kind)
    if not isinstance(msg, Mapping):
        raise SchemaError("", "message must be a map", "type", type(msg).__name__)
    _check_version(msg)
    try:
        k.check(msg)
    except _CheckError as f:
        raise f.to_error() from None


def _np_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Mapping):
        return dict(obj)
    raise TypeError(f"cannot serialize {type(obj).__name__}")


def encode(kind: str, msg: Mapping[str, Any]) -> bytes:
    """Validate ``msg`` as ``kind``, add ``"v": 1`` and pack it (msgpack map, float64 floats).

    A ``"v"`` already in ``msg`` must be 1.  Raises ``SchemaError``.
    """
    k = _kind(kind)
    if not isinstance(msg, Mapping):
        raise SchemaError("", "message must be a map", "type", type(msg).__name__)
    d = {"v": SCHEMA_VERSION, **msg}
    _check_version(d)
    try:
        k.check(d)
    except _CheckError as f:
        raise f.to_error() from None
    try:
        out: bytes = msgpack.packb(d, default=_np_default, use_bin_type=True)
    except Exception as e:  # e.g. a Mapping subclass holding something unpackable
        raise SchemaError("", f"cannot pack: {type(e).__name__}", "malformed") from None
    if len(out) > k.max_bytes:
        raise SchemaError("", f"payload larger than {k.max_bytes} bytes", "too_large", len(out))
    return out


def decode(kind: str, payload: bytes | bytearray | memoryview) -> dict[str, Any]:
    """Unpack and validate a ``kind`` payload; returns the map (including ``"v"``).

    Raises ``SchemaError`` — and only ``SchemaError`` — for anything that is not a valid
    ``kind`` message: oversized (checked before unpacking), garbage, trailing bytes, wrong
    types, lengths, ranges, NaN/inf, missing or unknown fields, another schema version.
    """
    k = _kind(kind)
    t = type(payload)
    if t is not bytes and not isinstance(payload, (bytes, bytearray, memoryview)):
        raise SchemaError("", "payload must be bytes", "type", t.__name__)
    n = len(payload)
    if n > k.max_bytes:
        raise SchemaError("", f"payload larger than {k.max_bytes} bytes", "too_large", n)
    try:
        msg = msgpack.unpackb(payload, raw=False, strict_map_key=True, use_list=True)
    except Exception as e:
        raise SchemaError("", f"not msgpack: {type(e).__name__}", "malformed") from None
    if type(msg) is not dict:
        raise SchemaError("", "message must be a map", "type", type(msg).__name__)
    _check_version(msg)
    try:
        k.check(msg)
    except _CheckError as f:
        raise f.to_error() from None
    return msg


def kind_for_key(key: object) -> str:
    """The message kind published / answered on ``key`` (a str, ``zenoh.KeyExpr`` or selector).

    Raises ``SchemaError`` (code ``unknown_key``) for keys outside the message key space.
    """
    try:
        return _keys.parse(key)[2]
    except ValueError as e:
        raise SchemaError("", str(e), "unknown_key") from None
