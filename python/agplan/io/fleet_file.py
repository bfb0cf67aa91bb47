"""Fleet scenario files: a scenario file with a `vehicles:` list instead of start/goal.

    name: two-pairs
    world: {builtin: paper}
    vehicles:
      - {name: g1, kind: ugv, start: [440, 70], goal: [890, 1100]}
      - {name: a1, kind: uav, escorts: g1, start: [440, 70, 18], goal: [890, 1100, 18]}
    links: [[a1, a2]]                 # optional: more 3-D link constraints
    separation: {uav_m: 10, ugv_m: 10}

UGV points are [x, y] on a road; UAV points [x, y, Z] with Z over the ground under the UGV
it escorts (at that UGV's start, resp. goal). `limits` at the top level apply to every
vehicle, a vehicle's own `limits` on top of them. Everything else as in scenario files.
"""
from __future__ import annotations

from pathlib import Path

from ..model.fleet import Fleet, Separation, Vehicle
from ..model.fields import Problems, checked, reads_file, unknown_keys
from .scenario_file import limits_of, load_solver, read_document, weights_of, world_of

__all__ = ["is_fleet_file", "load_fleet", "FLEET_KEYS", "VEHICLE_KEYS"]

FLEET_KEYS = ("name", "world", "vehicles", "links", "separation", "N", "dt", "limits",
              "weights", "solver", "seed")
VEHICLE_KEYS = ("name", "kind", "start", "goal", "escorts", "limits", "heading")


def is_fleet_file(path) -> bool:
    """Whether the scenario file holds a `vehicles:` list (False for anything else,
    including a file that cannot be read: the scenario reader then says why)."""
    try:
        doc = read_document(Path(path))
    except ValueError:
        return False
    return isinstance(doc, dict) and "vehicles" in doc


def _point(v, key: str, dim: int):
    shape = "[x, y, Z]" if dim == 3 else "[x, y]"
    if not isinstance(v, (list, tuple)) or len(v) != dim:
        raise ValueError(f"{key} must be {shape}, got {v!r}")
    return tuple(float(checked(f"{key}[{i}]", c, "number", finite=True)) for i, c in enumerate(v))


def _vehicles(items, shared: dict):
    """[(Vehicle with Z still over the ground), ...] from the `vehicles:` list."""
    if not isinstance(items, list) or not items:
        raise ValueError(f"vehicles must be a non-empty list, got {items!r}")
    out = []
    for i, d in enumerate(items):
        if not isinstance(d, dict):
            raise ValueError(f"vehicles[{i}] must be a mapping, got {d!r}")
        name = d.get("name")
        if not isinstance(name, str) or not name:
            raise ValueError(f"vehicles[{i}].name must be a non-empty string, got {name!r}")
        where = f"vehicle {name!r}"
        unknown_keys(d, VEHICLE_KEYS, f"{where}: ")
        kind = d.get("kind")
        if kind not in ("uav", "ugv"):
            raise ValueError(f"{where}: kind must be uav or ugv, got {kind!r}")
        dim = 3 if kind == "uav" else 2
        for k in ("start", "goal"):
            if k not in d:
                raise ValueError(f"{where}: {k}: missing")
        heading = d.get("heading")
        if heading is not None:
            heading = float(checked(f"{where}: heading", heading, "number", finite=True))
        escorts = d.get("escorts")
        if escorts is not None and not isinstance(escorts, str):
            raise ValueError(f"{where}: escorts must name a UGV, got {escorts!r}")
        out.append(Vehicle(name, kind, _point(d["start"], f"{where}: start", dim),
                           _point(d["goal"], f"{where}: goal", dim),
                           limits_of(d.get("limits"), f"{where}: limits", shared),
                           escorts=escorts, heading=heading))
    return out


def _over_ground(vehicles, ground):
    """UAV Z over the ground under its UGV (at that UGV's start and goal) -> absolute z.
    Every point is refused off the map before the ground is looked up (outside, it would
    be extrapolated), all of them in one message."""
    from ..model.validation import check_on_map, fmt_m
    problems = Problems("vehicles")
    for v in vehicles:
        for key, p in (("start", v.start), ("goal", v.goal)):
            with problems:
                check_on_map(ground, p[:2], f"vehicle {v.name!r}: {key} "
                                            f"[{', '.join(map(fmt_m, p))}]:", v.limits)
    problems.raise_any()
    by_name = {v.name: v for v in vehicles}
    out = []
    for v in vehicles:
        if v.kind == "uav":
            g = by_name.get(v.escorts)
            if g is None or g.kind != "ugv":
                what = "no vehicle of the fleet" if g is None else f"a {g.kind}"
                raise ValueError(f"vehicle {v.name!r}: escorts {v.escorts!r}, {what}; a UAV "
                                 f"escorts a UGV")
            s = (v.start[0], v.start[1], float(ground.height(*g.start)) + v.start[2])
            e = (v.goal[0], v.goal[1], float(ground.height(*g.goal)) + v.goal[2])
            v = Vehicle(v.name, v.kind, s, e, v.limits, escorts=v.escorts, heading=v.heading)
        out.append(v)
    return tuple(out)


@reads_file
def load_fleet(path):
    """(Fleet with absolute z, World or None for the built-in one, solver settings dict,
    seed or None) from a fleet scenario file; ValueError naming the key or the vehicle."""
    path = Path(path)
    doc = read_document(path)
    if not isinstance(doc, dict) or "vehicles" not in doc:
        raise ValueError(f"{path}: a fleet scenario file is a mapping with a vehicles: list")
    unknown_keys(doc, FLEET_KEYS, "")
    shared = vars(limits_of(doc.get("limits")))
    vehicles = _vehicles(doc["vehicles"], shared)
    world = world_of(doc.get("world"), path.parent)
    ground = world
    if ground is None:
        from ..world import paper_world
        ground = paper_world()
    vehicles = _over_ground(vehicles, ground)

    kw = {}
    if "N" in doc:
        kw["N"] = checked("N", doc["N"], "integer", finite=True)
    if "dt" in doc:
        kw["dt"] = float(checked("dt", doc["dt"], "number", finite=True))
    if "weights" in doc:
        kw["weights"] = weights_of(doc["weights"])
    links = doc.get("links") or []
    if not isinstance(links, list):
        raise ValueError(f"links must be a list of [A, B], got {links!r}")
    for i, link in enumerate(links):
        if not (isinstance(link, list) and len(link) == 2 and all(isinstance(n, str) for n in link)):
            raise ValueError(f"links[{i}] must be [A, B] (two vehicle names), got {link!r}")
    sep = doc.get("separation") or {}
    if not isinstance(sep, dict):
        raise ValueError(f"separation must be a mapping of uav_m, ugv_m, got {sep!r}")
    unknown_keys(sep, ("uav_m", "ugv_m"), "separation.")
    separation = Separation(**{k: Separation.metres(k, v) for k, v in sep.items()})
    fleet = Fleet(vehicles=vehicles, links=tuple(tuple(link) for link in links),
                  separation=separation, name=str(doc.get("name", path.stem)), **kw)
    fleet.validate(ground)
    solver, seed = load_solver(doc)
    return fleet, world, solver, seed
