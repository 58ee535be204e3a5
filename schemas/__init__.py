"""Message schemas of the soccer key space and the msgpack codec every service and test uses.

``encode(kind, msg) -> bytes`` / ``decode(kind, payload) -> dict`` validate against the JSON
Schema documents in ``schemas/json/<kind>.json`` and raise ``SchemaError`` (a ``ValueError``
naming the field). ``kind_for_key(key)`` maps a key of the key space to its kind; ``keys`` builds
and parses keys. See docs/messages.md.
"""

from . import keys
from .codec import (
    DEFAULT_MAX_PAYLOAD_BYTES,
    ENCODING,
    KIND_ALIASES,
    KINDS,
    MSGPACK_ENCODING,
    SCHEMA_VERSION,
    SchemaError,
    decode,
    encode,
    kind_for_key,
    max_payload_bytes,
    schema,
    validate,
)

__all__ = [
    "DEFAULT_MAX_PAYLOAD_BYTES",
    "ENCODING",
    "KINDS",
    "KIND_ALIASES",
    "MSGPACK_ENCODING",
    "SCHEMA_VERSION",
    "SchemaError",
    "decode",
    "encode",
    "keys",
    "kind_for_key",
    "max_payload_bytes",
    "schema",
    "validate",
]
