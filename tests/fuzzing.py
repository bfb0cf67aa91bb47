"""The fuzzing harness of tests/test_fuzz_readers.py: malformed inputs made from valid
ones, the check that a reader refuses them properly, and the count of cases tried.

Mutations (hypothesis strategies, drawn derandomised: the same cases on every run):
- `mutated(data)`: byte-level edits of a file (flips, overwrites, insertions, deletions,
  truncation), what a damaged disk or a careless edit does;
- `damaged(data)`: `mutated`, or the file emptied, cut in half or replaced by garbage;
- `edited(doc)`: a parsed document (YAML, JSON) with one to three edits at drawn places
  (a value replaced by one of the wrong kind, NaN, inf, a huge number, a deep nesting;
  a key removed; an unknown key added); it returns the edited document and the keys on
  the paths it edited, which a refusal must name.

`refused_properly(call, names, fields)` runs a reader and lets through a value or a
ValueError whose message names the file (one of `names`) and, for a document edit, the
field (one of `fields`); any other exception fails the test. `count(reader, outcome)`
records a case for the summary that tests/conftest.py prints at the end of the run.
"""
from __future__ import annotations

import collections
import math
import warnings

from hypothesis import strategies as st

# reader -> Counter of outcomes ("accepted", "refused"); printed by conftest's
# pytest_terminal_summary.
COUNTS: "collections.defaultdict[str, collections.Counter]" = collections.defaultdict(
    collections.Counter)


def count(reader: str, outcome: str) -> None:
    COUNTS[reader][outcome] += 1


@st.composite
def mutated(draw, data: bytes) -> bytes:
    """`data` after a few byte-level edits: flips, overwrites, insertions, deletions,
    truncation."""
    buf = bytearray(data)
    for _ in range(draw(st.integers(1, 6))):
        op = draw(st.sampled_from(["flip", "set", "insert", "delete", "truncate"]))
        at = draw(st.integers(0, max(0, len(buf) - 1)))
        if op == "flip" and buf:
            buf[at] ^= 1 << draw(st.integers(0, 7))
        elif op == "set" and buf:
            buf[at] = draw(st.integers(0, 255))
        elif op == "insert":
            buf[at:at] = draw(st.binary(min_size=1, max_size=16))
        elif op == "delete":
            del buf[at:at + draw(st.integers(1, 64))]
        elif op == "truncate":
            del buf[at:]
    return bytes(buf)


def damaged(data: bytes):
    """A strategy of damaged versions of `data`: byte edits mostly, sometimes the whole
    file emptied, halved or replaced by garbage."""
    return st.one_of(
        mutated(data), mutated(data), mutated(data),
        st.just(b""), st.just(data[:len(data) // 2]), st.binary(min_size=1, max_size=64),
        st.just(b"\x00" * 64), st.just("\u00e9\u00e8 not what it should be\n".encode("latin-1")))


# Words a text table (an ESRI ASCII grid) may hold in the place of one of its numbers.
WRONG_WORDS = st.sampled_from(["nan", "inf", "-inf", "1e308", "-1e308", "1e999", "-9999",
                               "0", "-1", "2.5", "1e-300", "x", "0x10", "1,5", "ncols",
                               "100000", "-0"])


@st.composite
def reworded(draw, data: bytes) -> bytes:
    """`data` (a text of whitespace-separated words) with one to four words replaced by
    numbers out of every range or words that are not numbers."""
    words = data.decode().split(" ")
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(words) - 1))
        head, sep, tail = words[i].partition("\n")
        words[i] = (draw(WRONG_WORDS) + sep + tail) if draw(st.booleans()) else (head + sep + draw(WRONG_WORDS))
    return " ".join(words).encode()


def _deep(depth: int):
    v = 1.0
    for _ in range(depth):
        v = [v]
    return v


# Values of the wrong kind or out of every range, for `edited`.
WRONG = st.sampled_from([
    None, True, False, 0, -1, 1.5, 1e308, -1e308, math.nan, math.inf, -math.inf, 10 ** 30,
    "", "x", "nan", "1e999", [], {}, [1.0, 2.0], [[[]]], {"a": 1}, [None, None, None],
    "\u00e9" * 3, _deep(60)])
KEY = st.sampled_from(["extra", "Start", "limts", "x", "", "nofly", "0"])


def paths(obj, prefix=(), items=8):
    """Every key path into a parsed document (the first `items` of each list)."""
    yield prefix
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from paths(v, prefix + (k,), items)
    elif isinstance(obj, list):
        for i, v in enumerate(obj[:items]):
            yield from paths(v, prefix + (i,), items)


def _at(obj, path):
    for k in path:
        obj = obj[k]
    return obj


@st.composite
def edited(draw, doc, max_edits: int = 3):
    """(an edited copy of `doc`, the string keys on the paths edited)."""
    import copy
    doc = copy.deepcopy(doc)
    keys = set()
    for _ in range(draw(st.integers(1, max_edits))):
        path = draw(st.sampled_from(list(paths(doc))))
        op = draw(st.sampled_from(["replace", "replace", "replace", "delete", "add"]))
        if not path and op != "add":
            keys = set()   # the whole document replaced: no field of it is left to name
        keys |= {k for k in path if isinstance(k, str)}
        # A copy: a later edit may reach into the value, which must stay as it is for the
        # next case (hypothesis replays the same draws).
        value = copy.deepcopy(draw(WRONG))
        if op == "add" and isinstance(_at(doc, path), dict):
            key = draw(KEY)
            _at(doc, path)[key] = value
            keys.add(key)
        elif op == "delete" and path:
            parent = _at(doc, path[:-1])
            del parent[path[-1]]
        elif path:
            _at(doc, path[:-1])[path[-1]] = value
        else:
            doc = value
    return doc, keys


def refused_properly(reader: str, call, names, fields=(), whole=()) -> str:
    """Run `call()`; "accepted" when it returns, "refused" when it raises a ValueError
    naming one of `names` (the file) and, when `fields` are given, one of them (the field
    edited) or one of the phrases `whole` (a message about the file as a whole, e.g. that
    an edit left nothing of what the file is for). Any other exception, or a message that
    names neither, fails the test."""
    with warnings.catch_warnings():
        # A warning (GDAL's about a raster without georeferencing, say) is printed, not
        # raised, for a user: it is neither a refusal nor a crash.
        warnings.simplefilter("ignore")
        try:
            call()
        except ValueError as e:
            msg = str(e)
            assert any(str(n) in msg for n in names), f"{reader}: the message names no file {list(names)}: {msg}"
            if fields:
                assert any(str(f) in msg for f in list(fields) + list(whole)), \
                    f"{reader}: the message names none of the fields {sorted(map(str, fields))}: {msg}"
            outcome = "refused"
        else:
            outcome = "accepted"
    count(reader, outcome)
    return outcome
