"""Scenario files: one YAML document with the world, start and goal, horizon, limits,
weights, solver settings and seed, validated with errors that name the key.

Paths in `world` are relative to the file. Z of `start` and `goal` is the UAV's height over
the ground under the UGV, as on the command line.
"""
from __future__ import annotations

import math
from dataclasses import fields
from pathlib import Path
from typing import Optional

from ..model.fields import Problems, checked, one_of, reads_file, unknown_keys
from ..model.scenario import EXPERIMENTS, Limits, Scenario, Weights

__all__ = ["load_scenario", "scenario_document", "save_scenario", "SOLVER_KEYS"]

TOP_KEYS = ("name", "world", "start", "goal", "N", "dt", "limits", "weights", "solver", "seed")
WORLD_KEYS = ("builtin", "npz", "dem", "max_slope_deg", "nodata", "road_mask", "road_width_m",
              "utm_cell", "nofly")
# solver key -> the kind its value must be (model.fields.KINDS; None allowed where the
# flag allows it).
SOLVER_KEYS = {"planner": "text", "particles": "integer", "iterations": "integer",
               "init": "text", "encoding": "text", "threads": "integer",
               "time_limit_s": "number", "options": "mapping", "lateral_limits": "bool",
               "smooth": "bool"}
_SOLVER_OPTIONAL = ("time_limit_s", "encoding")


def _yaml():
    try:
        import yaml
    except ImportError:
        raise ValueError("scenario files need PyYAML: pip install pyyaml") from None
    return yaml


def _number(v, key: str, integer: bool = False):
    return checked(key, v, "integer" if integer else "number", finite=True)


def _point(v, key: str):
    if not isinstance(v, (list, tuple)) or len(v) != 3:
        raise ValueError(f"{key} must be [x, y, Z], got {v!r}")
    return tuple(float(_number(c, f"{key}[{i}]")) for i, c in enumerate(v))


def world_of(d, base: Path):
    """The world `world:` names (None: the built-in one as it is)."""
    if d is None:
        return None
    if not isinstance(d, dict):
        raise ValueError(f"world must be a mapping, got {d!r}")
    unknown_keys(d, WORLD_KEYS, "world.")
    kinds = [k for k in ("builtin", "npz", "dem") if k in d]
    if len(kinds) != 1:
        raise ValueError(f"world needs exactly one of builtin, npz, dem, got {kinds or 'none'}")

    def path(key):
        v = d[key]
        if not isinstance(v, str) or not v:
            raise ValueError(f"world.{key} must be a file name, got {v!r}")
        return (base / v).resolve()

    nofly = path("nofly") if "nofly" in d else None
    if kinds[0] == "dem":
        from .terrain import DEFAULT_MAX_SLOPE_DEG, read_dem
        return read_dem(path("dem"),
                        max_slope_deg=_number(d.get("max_slope_deg", DEFAULT_MAX_SLOPE_DEG),
                                              "world.max_slope_deg"),
                        nodata=d.get("nodata", "obstacle"),
                        road_mask=path("road_mask") if "road_mask" in d else None,
                        road_width_m=_number(d.get("road_width_m", 8.0), "world.road_width_m"),
                        utm_cell=None if d.get("utm_cell") is None
                        else _number(d["utm_cell"], "world.utm_cell"),
                        nofly=nofly)
    extra = [k for k in d if k not in (kinds[0], "nofly")]
    if extra:
        raise ValueError(f"world.{extra[0]}: only for world.dem")
    if kinds[0] == "npz":
        from ..world import World
        p = path("npz")
        if not p.exists():
            raise ValueError(f"world.npz: {str(p)!r} does not exist")
        w = World.load(p)
        w.source = {"kind": "npz", "path": str(p)}
    else:
        one_of("world.builtin", d["builtin"], ("paper",))
        from ..world import paper_world
        w = paper_world()
        w.source = {"kind": "builtin", "name": "paper", "cell_size": float(w.cell_size)}
    if nofly is not None:
        from .nofly import read_nofly, with_nofly
        w = with_nofly(w, read_nofly(nofly, w.crs))
        w.source = {"kind": "user"}
    return w


def read_document(path: Path):
    """The YAML document of a scenario file, ValueError if it is missing or not YAML."""
    if not path.exists():
        raise ValueError(f"scenario file {str(path)!r} does not exist")
    yaml = _yaml()
    try:
        doc = yaml.safe_load(path.read_text())
        size = _expanded_size(doc, {})
    except yaml.YAMLError as e:   # one line: the parser's message shows the place on three
        raise ValueError(f"{path}: not YAML ({' '.join(str(e).split())})") from None
    except RecursionError:
        raise ValueError(f"{path}: nested too deeply to read") from None
    if size > MAX_VALUES:
        # Aliases of aliases (&a, *a) multiply: a few lines can stand for billions of
        # values, which every later step (a message showing one of them) would spell out.
        raise ValueError(f"{path}: its aliases (*NAME) expand to more than {MAX_VALUES:,} "
                         f"values; a scenario file is far smaller, write it without them")
    return doc


# More values than a scenario file holds (a fleet of a hundred vehicles has a few thousand).
MAX_VALUES = 100_000


def _expanded_size(node, seen: dict) -> int:
    """The number of values in `node` with every alias spelt out, counted once per
    distinct list or mapping (an alias is the same object again)."""
    if not isinstance(node, (list, dict)):
        return 1
    key = id(node)
    if key not in seen:
        seen[key] = MAX_VALUES + 1   # a node inside itself (a recursive alias) is too big
        items = node.values() if isinstance(node, dict) else node
        seen[key] = 1 + sum(_expanded_size(v, seen) for v in items)
    return seen[key]


@reads_file
def load_scenario(path):
    """(Scenario with absolute z, World or None for the built-in one, solver settings dict,
    seed or None) from a scenario file. Every part of the file is checked before any is
    refused: the ValueError names all that is wrong with it at once."""
    path = Path(path)
    doc = read_document(path)
    if not isinstance(doc, dict):
        raise ValueError(f"{path}: a scenario file is a mapping of {', '.join(TOP_KEYS)}")
    problems = Problems(path)
    with problems:
        unknown_keys(doc, TOP_KEYS, "")
    points = {}
    for k in ("start", "goal"):
        with problems:
            if k not in doc:
                raise ValueError(f"{k}: missing ([x, y, Z], Z over the ground under the UGV)")
            points[k] = _point(doc[k], k)
    kw = {}
    with problems:
        if "N" in doc:
            kw["N"] = _number(doc["N"], "N", integer=True)
    with problems:
        if "dt" in doc:
            kw["dt"] = float(_number(doc["dt"], "dt"))
    with problems:
        kw["limits"] = limits_of(doc.get("limits"), problems=problems)
    with problems:
        if "weights" in doc:
            kw["weights"] = weights_of(doc["weights"])
    solver = seed = None
    with problems:
        solver, seed = load_solver(doc, problems)
    world = None
    with problems:
        world = world_of(doc.get("world"), path.parent)
    problems.raise_any()

    start, goal = points["start"], points["goal"]
    ground = world
    if ground is None:
        from ..world import paper_world
        ground = paper_world()
    # Off the map the ground would be extrapolated: refuse the point before looking it up.
    from ..model.validation import check_on_map, fmt_m
    for key, p in (("start", start), ("goal", goal)):
        with problems:
            check_on_map(ground, p[:2], f"{key} [{', '.join(map(fmt_m, p))}]:")
    problems.raise_any()
    start = (start[0], start[1], float(ground.height(start[0], start[1])) + start[2])
    goal = (goal[0], goal[1], float(ground.height(goal[0], goal[1])) + goal[2])
    name = doc.get("name", path.stem)
    sc = Scenario.from_points(start, goal, name=str(name), **kw)
    sc.validate()
    return sc, world, solver, seed


def limits_of(d, where: str = "limits", base: Optional[dict] = None,
              problems: Optional[Problems] = None) -> Limits:
    """`limits:` (a mapping of Limits fields, or nothing) on top of the fields `base` sets;
    an infinite limit switches it off (YAML writes it .inf). Each bad key is kept in
    `problems` (or, without it, all of them raised together)."""
    if d is None:
        d = {}
    if not isinstance(d, dict):
        raise ValueError(f"{where} must be a mapping, got {d!r}")
    own = problems is None
    if own:
        problems = Problems(where)
    names = [f.name for f in fields(Limits)]
    with problems:
        unknown_keys(d, names, where + ".")
    kw = dict(base or {})
    for k, v in d.items():
        with problems:
            if k in names:
                kw[k] = math.inf if v == math.inf else float(_number(v, f"{where}.{k}"))
    if own:
        problems.raise_any()
    return Limits(**kw)


def weights_of(w) -> Weights:
    """`weights:` as [b1, ..., b5] or a mapping of b1..b5."""
    if isinstance(w, dict):
        unknown_keys(w, ("b1", "b2", "b3", "b4", "b5"), "weights.")
        return Weights(**{k: float(_number(v, f"weights.{k}")) for k, v in w.items()})
    if isinstance(w, list):
        return Weights.from_sequence([_number(v, f"weights[{i}]") for i, v in enumerate(w)])
    raise ValueError(f"weights must be [b1, ..., b5] or a mapping, got {w!r}")


def load_solver(doc: dict, problems: Optional[Problems] = None):
    """(solver settings dict, seed or None) of a scenario file's `solver:` and `seed:`.
    Each bad key is kept in `problems` (or, without it, all of them raised together)."""
    solver = doc.get("solver") or {}
    if not isinstance(solver, dict):
        raise ValueError(f"solver must be a mapping, got {solver!r}")
    own = problems is None
    if own:
        problems = Problems("solver")
    with problems:
        unknown_keys(solver, tuple(SOLVER_KEYS), "solver.")
    for k, v in solver.items():
        with problems:
            if k in SOLVER_KEYS:
                checked(f"solver.{k}", v, SOLVER_KEYS[k], optional=k in _SOLVER_OPTIONAL)
    seed = doc.get("seed")
    with problems:
        if seed is not None:
            _number(seed, "seed", integer=True)
    if own:
        problems.raise_any()
    return dict(solver), seed


def scenario_document(n: int, *, planner: str = "aiwpso", particles: Optional[int] = None,
                      iterations: Optional[int] = None, seed: int = 1) -> dict:
    """The paper's Experiment n as a scenario file's contents (the built-in world)."""
    if n not in EXPERIMENTS:
        raise ValueError(f"experiment must be one of 1..4, got {n!r}")
    from .. import _core
    swarm = _core.PsoConfig()  # the swarm planners' defaults (planners.PSO_DEFAULTS)
    start, goal = EXPERIMENTS[n]
    sc = Scenario.from_points(start, goal)
    return {
        "name": f"experiment {n}",
        "world": {"builtin": "paper"},
        "start": list(start), "goal": list(goal),
        "N": sc.N, "dt": sc.dt,
        "limits": {f.name: getattr(sc.limits, f.name) for f in fields(Limits)},
        "weights": list(sc.weights.as_tuple()),
        "solver": {"planner": planner,
                   "particles": particles or swarm.particles,
                   "iterations": iterations or swarm.iterations,
                   "init": "guided"},
        "seed": seed,
    }


def save_scenario(doc: dict, path) -> None:
    yaml = _yaml()
    text = ("# agplan scenario: start/goal Z is the UAV's height over the ground under the UGV;\n"
            "# world paths are relative to this file.\n"
            + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None))
    Path(path).write_text(text)
