"""Parameter fields that carry their own check: :func:`param` and :class:`ParamGroup`.

A parameter group is a frozen dataclass deriving from :class:`ParamGroup` whose fields are
written ``name: float = param(default, "positive")``; the group checks every field that names a
check when it is built (a ``ValueError`` naming the class, the field, what it must be and the
value) and then its own constraints between fields (:meth:`ParamGroup._validate`).  No list of
names is kept by hand: adding a field with its check is all it takes.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import field
from typing import Any, TypeVar

__all__ = ["CHECKS", "ParamGroup", "param"]

T = TypeVar("T")


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _positive(v: Any) -> bool:
    return _is_number(v) and math.isfinite(v) and v > 0.0


def _non_negative(v: Any) -> bool:
    return _is_number(v) and math.isfinite(v) and v >= 0.0


def _count(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= 0


# check name → (test, what it requires)
CHECKS: dict[str, tuple[Callable[[Any], bool], str]] = {
    "positive": (_positive, "finite and > 0"),
    "non_negative": (_non_negative, "finite and >= 0"),
    "positive_or_inf": (lambda v: _is_number(v) and v > 0.0, "> 0 (inf: no limit)"),
    "positive_or_none": (lambda v: v is None or _positive(v), "None or finite and > 0"),
    "fraction": (lambda v: _is_number(v) and 0.0 <= v <= 1.0, "within [0, 1]"),
    "share": (lambda v: _is_number(v) and 0.0 < v <= 1.0, "within (0, 1]"),
    "onset": (lambda v: _is_number(v) and 0.0 <= v < 1.0, "within [0, 1)"),
    "at_least_one": (lambda v: _is_number(v) and math.isfinite(v) and v >= 1.0, "finite and >= 1"),
    "count": (_count, "an int >= 0"),
    "positive_count": (lambda v: _count(v) and v >= 1, "an int >= 1"),
    "switch": (lambda v: isinstance(v, bool), "a bool"),
    "any": (lambda v: _is_number(v) and math.isfinite(v), "a finite number"),
}


def param(default: Any, check: str) -> Any:
    """A parameter field with its default and the name of its check (see ``CHECKS``)."""
    if check not in CHECKS:
        raise ValueError(f"unknown parameter check {check!r}")
    return field(default=default, metadata={"check": check})


class ParamGroup:
    """Validates every field of a parameter group from its ``check`` metadata (a field without
    one, a nested group say, is left to the group's :meth:`_validate`)."""

    __slots__ = ()

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            check = f.metadata.get("check")
            if check is None:
                continue
            ok, what = CHECKS[check]
            value = getattr(self, f.name)
            if not ok(value):
                raise ValueError(f"{type(self).__name__}.{f.name} must be {what}, got {value!r}")
        self._validate()

    def _validate(self) -> None:
        """Constraints between fields of the group (override where there are some)."""

    def replace(self: T, **changes: Any) -> T:
        return dataclasses.replace(self, **changes)  # type: ignore[type-var]
