"""The ``msgpack`` codec plugin of zenoh-cli (entry points ``zenoh_cli.codecs.encoders`` /
``zenoh_cli.codecs.decoders``, declared in pyproject.toml).

- ``encode(key, value)``: ``value`` is JSON text; on a key of the soccer message key space it is
  validated as that key's kind (``"v": 1`` added), so ``zenoh put --encoder msgpack`` cannot
  send a malformed goal.  Keys outside ``soccer/`` are packed as plain msgpack, unchecked; a
  ``soccer/...`` key that is not a message key (or a wildcard) is refused.
- ``decode(key, payload)``: msgpack → one line of JSON.  On a message key the payload is
  validated first (a bad one raises ``SchemaError``; zenoh-cli logs it and skips the sample);
  other keys are rendered unchecked.

JSON has no infinity: the decoder writes ±inf as the strings ``"inf"`` / ``"-inf"`` (and NaN,
only possible on unchecked keys, as ``"nan"``); bytes as ``{"$base64": "..."}``.  The encoder
takes back ``"inf"`` / ``"-inf"`` / ``"+inf"`` / ``"Infinity"`` / ``"-Infinity"`` strings, and
the bare ``Infinity`` literal, in number fields that allow infinity (IR ranges).
"""

from __future__ import annotations

import base64
import json
import math
import sys
from collections.abc import Mapping
from types import TracebackType
from typing import Any, Final

import msgpack

from .codec import SchemaError, kind_for_key, schema
from .codec import decode as _decode
from .codec import encode as _encode

__all__ = ["decode", "encode", "to_json", "to_json_value"]


def _one_line_schema_errors(
    previous: Any,
) -> Any:
    """A ``sys.excepthook`` that reports a ``SchemaError`` escaping zenoh-cli (``zenoh put``
    with a bad value) in one line, without a traceback; anything else as before."""

    def hook(kind: type[BaseException], exc: BaseException, tb: TracebackType | None) -> None:
        if isinstance(exc, SchemaError):
            print(f"zenoh: value refused by the msgpack codec: {exc}", file=sys.stderr)
            return
        previous(kind, exc, tb)

    return hook


# zenoh-cli calls encode() outside any handler: a refused value would end it with a traceback.
# This module is loaded by zenoh-cli as its codec plugin (and by tests, where the hook is unused).
sys.excepthook = _one_line_schema_errors(sys.excepthook)

_INF_STRINGS: Final = {
    "inf": math.inf,
    "+inf": math.inf,
    "infinity": math.inf,
    "+infinity": math.inf,
    "-inf": -math.inf,
    "-infinity": -math.inf,
}


def _is_message_key(key: str) -> bool:
    return key == "soccer" or key.startswith("soccer/")


def to_json_value(x: Any) -> Any:
    """A JSON-compatible copy of a decoded message (non-finite floats and bytes made explicit)."""
    if isinstance(x, float):
        if math.isfinite(x):
            return x
        return "nan" if x != x else ("inf" if x > 0 else "-inf")
    if isinstance(x, dict):
        return {
            (k.hex() if isinstance(k, bytes) else str(k)): to_json_value(v) for k, v in x.items()
        }
    if isinstance(x, (list, tuple)):
        return [to_json_value(v) for v in x]
    if isinstance(x, (bytes, bytearray)):
        return {"$base64": base64.b64encode(bytes(x)).decode("ascii")}
    if isinstance(x, msgpack.ExtType):
        return {"$ext": x.code, "$base64": base64.b64encode(x.data).decode("ascii")}
    if isinstance(x, msgpack.Timestamp):
        return x.to_unix()
    return x


def to_json(x: Any) -> str:
    """One line of strict JSON (``allow_nan=False``)."""
    return json.dumps(to_json_value(x), allow_nan=False, ensure_ascii=False, separators=(",", ":"))


def _revive(s: Mapping[str, Any], root: Mapping[str, Any], x: Any) -> Any:
    """Turn "inf"-like strings back into floats where the schema allows infinity."""
    if "$ref" in s:
        name = str(s["$ref"]).removeprefix("#/$defs/")
        return _revive(root.get("$defs", {}).get(name, {}), root, x)
    if isinstance(x, str) and s.get("x-allowInf"):
        v = _INF_STRINGS.get(x.lower())
        return x if v is None else v
    if isinstance(x, dict):
        props = s.get("properties", {})
        addl = s.get("additionalProperties")
        out: dict[str, Any] = {}
        for k, v in x.items():
            sub = props.get(k, addl if isinstance(addl, Mapping) else None)
            out[k] = _revive(sub, root, v) if isinstance(sub, Mapping) else v
        return out
    if isinstance(x, list):
        items = s.get("items")
        if isinstance(items, Mapping):
            return [_revive(items, root, v) for v in x]
    return x


def encode(key: Any, value: str) -> bytes:
    """zenoh-cli encoder: JSON text → msgpack, validated by the kind of ``key``."""
    k = str(key)
    try:
        obj = json.loads(value)
    except (ValueError, TypeError) as e:
        raise SchemaError("", f"value is not JSON: {e}", "malformed") from None
    if not _is_message_key(k):
        try:
            out: bytes = msgpack.packb(obj, use_bin_type=True)
        except Exception as e:
            raise SchemaError("", f"cannot pack: {type(e).__name__}", "malformed") from None
        return out
    kind = kind_for_key(k)
    if not isinstance(obj, dict):
        raise SchemaError("", "message must be a JSON object", "type", type(obj).__name__)
    doc = schema(kind)
    return _encode(kind, _revive(doc, doc, obj))


def decode(key: Any, value: bytes) -> str:
    """zenoh-cli decoder: msgpack → one line of JSON (validated on message keys)."""
    k = str(key)
    if _is_message_key(k):
        try:
            kind = kind_for_key(k)
        except SchemaError:
            kind = None
        if kind is not None:
            return to_json(_decode(kind, bytes(value)))
    try:
        obj = msgpack.unpackb(bytes(value), raw=False, strict_map_key=False)
    except Exception as e:
        raise SchemaError("", f"not msgpack: {type(e).__name__}", "malformed") from None
    return to_json(obj)
