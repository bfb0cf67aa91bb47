"""Events files (agplan simulate --events FILE.yaml): what becomes known at time t.

    events:
      - {t: 15.0, nofly: [[x, y], [x, y], ...]}     # a new no-fly polygon, from t on
      - {t: 20.0, block: [[x, y], [x, y], ...]}     # road no UGV may enter, from t on
      - {t: 10.0, delay: {vehicle: ugv, s: 5.0}}    # that UGV stands still s seconds from t

Checked as scenario files are (model.fields): every problem of the file is named in one
message, each by its event (`events[2].nofly`) and the value given. A polygon must be
closed (at least 3 distinct vertices enclosing an area; a last vertex repeating the first
is dropped), simple (no two edges cross or touch but neighbours at their shared vertex)
and on the map; the vehicle one of the run's (`uav`, `ugv` for a pair); t within the
horizon [0, N dt).
"""
from __future__ import annotations

from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from ..model.events import KINDS, Event
from ..model.fields import Problems, checked, reads_file, unknown_keys

__all__ = ["load_events", "events_of", "check_polygon", "PAIR_VEHICLES"]

PAIR_VEHICLES = ("uav", "ugv")
# Which vehicles a delay may hold: a UGV (the pair's UAV waits with it).
_DELAY_KEYS = ("vehicle", "s")


def _cross(o, a, b) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _segments_meet(p1, p2, q1, q2) -> bool:
    """Whether the closed segments p1-p2 and q1-q2 share a point."""
    d1, d2 = _cross(q1, q2, p1), _cross(q1, q2, p2)
    d3, d4 = _cross(p1, p2, q1), _cross(p1, p2, q2)
    if ((d1 > 0 > d2) or (d1 < 0 < d2)) and ((d3 > 0 > d4) or (d3 < 0 < d4)):
        return True

    def on(a, b, c):   # c on the segment a-b, given collinear
        return (min(a[0], b[0]) <= c[0] <= max(a[0], b[0])
                and min(a[1], b[1]) <= c[1] <= max(a[1], b[1]))
    return ((d1 == 0 and on(q1, q2, p1)) or (d2 == 0 and on(q1, q2, p2))
            or (d3 == 0 and on(p1, p2, q1)) or (d4 == 0 and on(p1, p2, q2)))


def check_polygon(value, where: str, bounds) -> tuple:
    """The polygon `value` ([[x, y], ...]) as a tuple of vertices, or ValueError naming
    `where` and the value: not a list of points, not closed, not simple, off the map
    (`bounds` = (xmin, xmax, ymin, ymax))."""
    if not isinstance(value, (list, tuple)) or not all(
            isinstance(p, (list, tuple)) and len(p) == 2 for p in value):
        raise ValueError(f"{where} must be a list of [x, y] vertices, got {value!r}")
    pts = [tuple(checked(f"{where}[{i}][{j}]", c, "number", finite=True) for j, c in enumerate(p))
           for i, p in enumerate(value)]
    if len(pts) > 1 and pts[0] == pts[-1]:
        pts = pts[:-1]                      # closed explicitly: the ring is the rest
    not_closed = (f"{where} is not a closed polygon (it needs at least 3 distinct vertices "
                  f"enclosing an area), got {value!r}")
    if len(set(pts)) < 3:
        raise ValueError(not_closed)
    n = len(pts)
    for i in range(n):
        for j in range(i + 1, n):
            if j == i + 1 or (i == 0 and j == n - 1):
                if pts[i] == pts[(i + 1) % n] or pts[j] == pts[(j + 1) % n]:
                    raise ValueError(f"{where} is not a simple polygon (vertex {i} repeats), "
                                     f"got {value!r}")
                continue      # neighbours share a vertex
            if _segments_meet(pts[i], pts[(i + 1) % n], pts[j], pts[(j + 1) % n]):
                raise ValueError(f"{where} is not a simple polygon (edges {i} and {j} cross "
                                 f"or touch), got {value!r}")
    a = np.asarray(pts, dtype=float)
    if abs(float(np.sum(a[:, 0] * np.roll(a[:, 1], -1) - np.roll(a[:, 0], -1) * a[:, 1]))) <= 1e-9:
        raise ValueError(not_closed)
    xmin, xmax, ymin, ymax = bounds
    for i, (x, y) in enumerate(pts):
        if not (xmin <= x <= xmax and ymin <= y <= ymax):
            raise ValueError(f"{where}[{i}] = [{x:g}, {y:g}] is outside the map "
                             f"x [{xmin:g}, {xmax:g}], y [{ymin:g}, {ymax:g}]")
    return tuple(pts)


def _event(item, where: str, bounds, horizon_s: float, vehicles: Sequence[str]) -> Event:
    if isinstance(item, Event):   # as a file writes it, checked the same way
        item = {"t": item.t, item.kind: ([list(p) for p in item.polygon or ()]
                                         if item.kind != "delay"
                                         else {"vehicle": item.vehicle, "s": item.s})}
    if not isinstance(item, dict):
        raise ValueError(f"{where} must be a mapping of t and one of {', '.join(KINDS)}, "
                         f"got {item!r}")
    unknown_keys(item, ("t",) + KINDS, f"{where}.")
    kinds = [k for k in KINDS if k in item]
    if len(kinds) != 1:
        raise ValueError(f"{where} needs exactly one of {', '.join(KINDS)}, "
                         f"got {', '.join(kinds) or 'none'}")
    kind = kinds[0]
    if "t" not in item:
        raise ValueError(f"{where}.t: missing (the time, s, the event becomes known)")
    t = checked(f"{where}.t", item["t"], "number", finite=True, minimum=0, below=horizon_s,
                note="(the horizon, s)")
    if kind != "delay":
        return Event(t, kind, check_polygon(item[kind], f"{where}.{kind}", bounds))
    d = item["delay"]
    if not isinstance(d, dict):
        raise ValueError(f"{where}.delay must be a mapping of vehicle and s, got {d!r}")
    unknown_keys(d, _DELAY_KEYS, f"{where}.delay.")
    for key in _DELAY_KEYS:
        if key not in d:
            raise ValueError(f"{where}.delay.{key}: missing")
    who = checked(f"{where}.delay.vehicle", d["vehicle"], "text")
    if who not in vehicles:
        raise ValueError(f"{where}.delay.vehicle: unknown vehicle {who!r} (this run's: "
                         f"{', '.join(vehicles)})")
    s = checked(f"{where}.delay.s", d["s"], "number", finite=True, above=0, note="(seconds)")
    return Event(t, "delay", vehicle=who, s=s)


def events_of(items: Iterable, world, horizon_s: float,
              vehicles: Sequence[str] = PAIR_VEHICLES, what: str = "events") -> list:
    """The events of `items` (mappings as an events file has them, or Event objects),
    checked against the world's map, the horizon and the vehicles' names, in order of
    time (events of one time in the order given). ValueError naming every bad event."""
    if not isinstance(items, (list, tuple)):
        raise ValueError(f"{what} must be a list of events, got {items!r}")
    problems = Problems(what)
    out = []
    for i, item in enumerate(items):
        with problems:
            out.append(_event(item, f"{what}[{i}]", world.bounds, float(horizon_s), vehicles))
    problems.raise_any()
    return sorted(out, key=lambda e: e.t)


@reads_file
def load_events(path, world, horizon_s: float, vehicles: Sequence[str] = PAIR_VEHICLES) -> list:
    """The events of an events file (see the module's docstring); ValueError naming the
    file and every bad event."""
    from .scenario_file import read_document
    path = Path(path)
    try:
        doc = read_document(path)
    except ValueError as e:
        raise ValueError(str(e).replace("scenario file", "events file")) from None
    if not isinstance(doc, dict) or "events" not in doc:
        raise ValueError(f"{path}: an events file is a mapping with the key events (a list)")
    unknown_keys(doc, ("events",), "")
    try:
        return events_of(doc["events"], world, horizon_s, vehicles)
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from None

