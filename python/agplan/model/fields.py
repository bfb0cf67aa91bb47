"""The one scheme for what users type (scenario files, --option, plan()'s settings, the
arguments of reproduce): a key is either one of the keys allowed where it stands or
refused, and a value is checked against its kind and its bounds. Every refusal is a
ValueError that names the key as the user wrote it and the value given:

    solver.particles must be an integer, got 'many'
    particles must be an integer >= 2, got 1
    limits.link: unknown key (allowed: uav_v_max, ...)

Bounds a struct checks itself (the core's validate()) are left to it; this module checks
what a value is before it is handed on.
"""
from __future__ import annotations

import math
import numbers
from typing import Iterable

import numpy as np

__all__ = ["KINDS", "unknown_keys", "checked"]

# What a value of each kind is, as the messages say it.
KINDS = {"number": "a number", "integer": "an integer", "bool": "true or false",
         "text": "text", "mapping": "a mapping"}


def unknown_keys(given: Iterable[str], allowed: Iterable[str], where: str = "") -> None:
    """ValueError naming the first key of `given` not in `allowed` (`where` is the
    key's prefix, e.g. "limits.")."""
    allowed = tuple(allowed)
    for key in given:
        if key not in allowed:
            raise ValueError(f"{where}{key}: unknown key (allowed: {', '.join(allowed)})")


def _is_kind(value, kind: str) -> bool:
    if kind == "bool":
        return isinstance(value, (bool, np.bool_))
    if isinstance(value, (bool, np.bool_)):
        return False
    if kind == "number":
        return isinstance(value, numbers.Real)
    if kind == "integer":
        return isinstance(value, numbers.Integral)
    if kind == "text":
        return isinstance(value, str)
    if kind == "mapping":
        return isinstance(value, dict)
    raise ValueError(f"kind must be one of {', '.join(KINDS)}, got {kind!r}")


def _bound(x) -> str:
    # 2**64 reads better as 2^64
    if isinstance(x, int) and x >= 2**32 and x & (x - 1) == 0:
        return f"2^{x.bit_length() - 1}"
    return f"{x:g}"


def checked(name: str, value, kind: str, *, minimum=None, below=None, finite: bool = False,
            optional: bool = False, note: str = ""):
    """`value` if it is of `kind` (one of KINDS) and within the bounds, else ValueError
    naming `name`: `minimum` (inclusive) and `below` (exclusive) bound a number or an
    integer, `finite` refuses inf and nan, `optional` lets None through, and `note` is
    added to the message (e.g. "(0 = all cores)"). A number comes back as a float, an
    integer as an int, a truth value as a bool."""
    if value is None and optional:
        return None
    bounds = (f" >= {_bound(minimum)}" if minimum is not None and below is None else
              f" in [{_bound(minimum)}, {_bound(below)})" if minimum is not None else
              f" < {_bound(below)}" if below is not None else "")
    what = KINDS.get(kind, kind) + bounds + (f" {note}" if note else "")
    if not _is_kind(value, kind):
        raise ValueError(f"{name} must be {what}, got {value!r}")
    if kind == "bool":
        return bool(value)
    if kind not in ("number", "integer"):
        return value
    if finite and not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if (minimum is not None and not value >= minimum) or (below is not None and not value < below):
        raise ValueError(f"{name} must be {what}, got {value!r}")
    return int(value) if kind == "integer" else float(value)
