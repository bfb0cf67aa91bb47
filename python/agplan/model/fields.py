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

import difflib
import functools
import math
import numbers
from contextlib import contextmanager
from typing import Iterable

import numpy as np

__all__ = ["KINDS", "unknown_keys", "checked", "one_of", "Problems", "naming_file",
           "reads_file"]

# What a value of each kind is, as the messages say it.
KINDS = {"number": "a number", "integer": "an integer", "bool": "true or false",
         "text": "text", "mapping": "a mapping"}


def unknown_keys(given: Iterable[str], allowed: Iterable[str], where: str = "") -> None:
    """ValueError naming every key of `given` not in `allowed`, in one message (`where`
    is the keys' prefix, e.g. "limits."), with a guess for a key close to an allowed one
    ("w_mx: unknown key (allowed: w_max, w_min); did you mean w_max?")."""
    allowed = tuple(allowed)
    bad = [key for key in given if key not in allowed]
    if not bad:
        return
    guesses = {key: close[0] for key in bad
               if (close := difflib.get_close_matches(str(key), allowed, n=1, cutoff=0.75))}
    if len(bad) == 1:
        hints = [f"did you mean {guess}?" for guess in guesses.values()]
    else:
        hints = [f"did you mean {guess} for {key}?" for key, guess in guesses.items()]
    raise ValueError(f"{', '.join(f'{where}{key}' for key in bad)}: unknown "
                     f"key{'s' if len(bad) > 1 else ''} (allowed: {', '.join(allowed)})"
                     + "".join(f"; {hint}" for hint in hints))


class Problems:
    """What is wrong with a document, collected so that one run reports all of it: each
    check that stands on its own runs in `with problems:`, which keeps its ValueError and
    goes on; raise_any() then raises them together, as "WHAT: 3 problems: ...; ...; ..."
    (a single one as it is)."""

    def __init__(self, what):
        self.what, self.found = what, []

    def __enter__(self):
        return self

    def __exit__(self, kind, err, tb):
        if kind is not None and issubclass(kind, ValueError):
            self.found.append(str(err))
            return True
        return False

    def raise_any(self) -> None:
        if len(self.found) == 1:
            raise ValueError(self.found[0])
        if self.found:
            raise ValueError(f"{self.what}: {len(self.found)} problems: " + "; ".join(self.found))


def _is_kind(value, kind) -> bool:
    if isinstance(kind, type):
        return isinstance(value, kind)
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


def _bounds_text(minimum, above, below, maximum) -> str:
    lo = (f"[{_bound(minimum)}" if minimum is not None else
          f"({_bound(above)}" if above is not None else "")
    hi = (f"{_bound(below)})" if below is not None else
          f"{_bound(maximum)}]" if maximum is not None else "")
    if lo and hi:
        return f" in {lo}, {hi}"
    if lo:
        return f" >= {_bound(minimum)}" if minimum is not None else f" > {_bound(above)}"
    if hi:
        return f" < {_bound(below)}" if below is not None else f" <= {_bound(maximum)}"
    return ""


def checked(name: str, value, kind, *, minimum=None, above=None, below=None, maximum=None,
            finite: bool = False, optional: bool = False, note: str = ""):
    """`value` if it is of `kind` (one of KINDS, or a class such as Margins: an instance
    of it) and within the bounds, else ValueError
    naming `name`: `minimum` and `above` bound a number or an integer from below
    (inclusive, exclusive), `below` and `maximum` from above (exclusive, inclusive),
    `finite` refuses inf and nan, `optional` lets None through, and `note` is added to
    the message (e.g. "(0 = all cores)"). A number comes back as a float, an integer as
    an int, a truth value as a bool."""
    if value is None and optional:
        return None
    bounds = _bounds_text(minimum, above, below, maximum)
    what = ((f"an agplan.{kind.__name__}" if isinstance(kind, type) else KINDS.get(kind, kind))
            + bounds + (f" {note}" if note else ""))
    if not _is_kind(value, kind):
        raise ValueError(f"{name} must be {what}, got {value!r}")
    if kind == "bool":
        return bool(value)
    if kind not in ("number", "integer"):
        return value
    if finite and not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if ((minimum is not None and not value >= minimum) or (above is not None and not value > above)
            or (below is not None and not value < below)
            or (maximum is not None and not value <= maximum)):
        raise ValueError(f"{name} must be {what}, got {value!r}")
    return int(value) if kind == "integer" else float(value)


def one_of(name: str, value, choices: Iterable):
    """`value` if it is one of `choices` (words: a planner, an initialisation, a part of
    the report), else ValueError naming `name`, the choices and the value."""
    choices = tuple(choices)
    if not (isinstance(value, str) and value in choices):
        raise ValueError(f"{name} must be one of {', '.join(choices)}, got {value!r}")
    return value


@contextmanager
def naming_file(path):
    """Every refusal inside names the file it is about: a ValueError whose message does
    not hold `path` gets it in front ("PATH: MESSAGE"), and a document nested too deeply
    for the parser (RecursionError) is refused as one."""
    try:
        yield
    except RecursionError:
        raise ValueError(f"{path}: nested too deeply to read") from None
    except ValueError as e:
        if str(path) in str(e):
            raise
        raise ValueError(f"{path}: {e}") from None


def reads_file(fn):
    """A reader fn(path, ...) whose refusals name `path` (naming_file)."""
    @functools.wraps(fn)
    def read(path, *args, **kwargs):
        with naming_file(path):
            return fn(path, *args, **kwargs)
    return read
