"""A deterministic world with the features of the paper's map (docs/model.md §1).

The paper's map is not published. This generator builds one of the same size and kind:
mountains as a sum of smooth bumps (a few low ones the UAV could top, most far above its
35 m ceiling), flat winding roads at elevation 0 (the only drivable cells), terrain rising
smoothly from the road edge, and circular no-fly zones, two of them straddling the road of
Experiment 1. Roads are built from routes: polylines whose corners are rounded with
circular arcs, so every centreline has a known minimum turn radius, and two routes that
share waypoints share their centreline exactly (junctions come out as smooth forks).
"""
from __future__ import annotations

import hashlib
import math
import numbers
import os
import tempfile
from pathlib import Path
from typing import Dict, List, Sequence, Tuple

import numpy as np

from . import grid as grid_module
from .grid import World, check_cells, circle

__all__ = ["paper_world", "ROUTES", "ZONES", "route_centreline", "fillet_polyline",
           "MAP_SIZE", "SEED"]

SEED = 672                    # the paper's article number; any fixed value would do
MAP_SIZE = (1000.0, 1200.0)   # x extent, y extent (m)

# Routes: (waypoints, half-width m, corner radius m). Consecutive routes share prefixes,
# so the trunk is one centreline; where they part, each rounds its own corner (a fork).
ROUTES: Dict[str, Tuple[Sequence[Tuple[float, float]], float, float]] = {
    # South road from its west end, the winding trunk north, then the northern road
    # that holds the goals of Experiments 1-3 (its line passes (803, 1079), (880, 1099)).
    "trunk_west": ([(430, 68), (610, 68), (610, 250), (520, 420), (560, 600), (700, 760),
                    (745, 1064), (900, 1104)], 15.0, 60.0),
    # The same trunk entered from the east part of the south road (Experiment 2).
    "trunk_east": ([(770, 68), (610, 68), (610, 250), (520, 420), (560, 600), (700, 760),
                    (745, 1064), (900, 1104)], 15.0, 60.0),
    # South road itself, wider, continuing as a branch to the north-east (a dead end).
    "south_east": ([(430, 68), (770, 68), (870, 130), (905, 262)], 18.0, 60.0),
    # Branch to the goal of Experiment 4, forking off the trunk at (700, 760).
    "branch_exp4": ([(610, 250), (520, 420), (560, 600), (700, 760), (623, 965)], 13.0, 80.0),
    # Dead-end branch to the west, forking off at (520, 420).
    "branch_west": ([(610, 250), (520, 420), (420, 450), (335, 525)], 12.0, 60.0),
}

# No-fly zones (centre x, centre y, radius). The first two straddle the road of
# Experiment 1, so the UAV must fly around them while the UGV drives underneath.
ZONES: List[Tuple[float, float, float]] = [
    (610.0, 170.0, 30.0),    # on the trunk's first straight, north of the south road
    (631.0, 680.0, 32.0),    # on the trunk's straight from (560, 600) to (700, 760)
    (800.0, 470.0, 30.0),    # over the mountains east of the trunk
    (330.0, 300.0, 28.0),    # over the mountains west of the trunk
    (540.0, 1040.0, 35.0),   # north-west, beyond the Experiment 4 branch
]
_ROAD_ZONES = 2              # how many of ZONES are over a road (terrain kept low round them)


def _smoothstep(t):
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def fillet_polyline(points, radius: float, spacing: float = 0.5):
    """Round every interior corner of a polyline with a circular arc of `radius`.

    Returns (dense (k, 2) centreline sampled about every `spacing` m, list of the corner
    radii used). Raises ValueError when two neighbouring arcs do not fit on a segment.
    """
    P = np.asarray(points, dtype=float)
    d = np.diff(P, axis=0)
    L = np.hypot(d[:, 0], d[:, 1])
    u = d / L[:, None]
    # Tangent length of each interior corner: R tan(turn / 2).
    turn = np.arctan2(u[:-1, 0] * u[1:, 1] - u[:-1, 1] * u[1:, 0],
                      np.einsum("ij,ij->i", u[:-1], u[1:]))
    t = radius * np.tan(np.abs(turn) / 2.0)
    used = np.concatenate([[0.0], t]) + np.concatenate([t, [0.0]])
    if np.any(used > L + 1e-9):
        k = int(np.argmax(used - L))
        raise ValueError(f"corner arcs of radius {radius} do not fit on segment {k} "
                         f"({P[k].tolist()} -> {P[k + 1].tolist()}, {L[k]:.1f} m)")
    out = []
    cur = P[0]
    for k in range(len(P) - 1):
        end = P[k + 1] - (u[k] * t[k] if k < len(t) else 0.0)
        n = max(1, int(math.ceil(np.hypot(*(end - cur)) / spacing)))
        out.append(cur + (end - cur) * (np.arange(n) / n)[:, None])
        cur = end
        if k < len(t) and t[k] > 0:
            # Arc from the tangent point on segment k to the one on segment k + 1.
            s = 1.0 if turn[k] > 0 else -1.0
            normal = np.array([-u[k, 1], u[k, 0]]) * s
            centre = cur + normal * radius
            a0 = math.atan2(cur[1] - centre[1], cur[0] - centre[0])
            m = max(2, int(math.ceil(radius * abs(turn[k]) / spacing)))
            ang = a0 + s * np.abs(turn[k]) * (np.arange(m) / m)
            out.append(centre + radius * np.column_stack([np.cos(ang), np.sin(ang)]))
            cur = P[k + 1] + u[k + 1] * t[k]
    out.append(P[-1][None])
    radii = [radius] * int(np.count_nonzero(t > 0))
    return np.concatenate(out), radii


def route_centreline(name: str, spacing: float = 0.5) -> np.ndarray:
    """The dense centreline (k, 2) of one of ROUTES."""
    pts, _, radius = ROUTES[name]
    return fillet_polyline(pts, radius, spacing)[0]


def _bumps(X1, Y1, centres, heights, sx, sy):
    """Sum of axis-aligned Gaussian bumps on the grid given by the 1-D axes X1, Y1
    (separable, so each bump costs an outer product, not a full-grid exp)."""
    H = np.zeros((len(Y1), len(X1)))
    for (cx, cy), h, a, b in zip(centres, heights, sx, sy):
        gx = np.exp(-0.5 * ((X1 - cx) / a) ** 2)
        gy = np.exp(-0.5 * ((Y1 - cy) / b) ** 2)
        H += h * np.outer(gy, gx)
    return H


def paper_world(cell_size: float = 2.0) -> World:
    """The paper-like world: 1000 m x 1200 m, origin (0, 0) at the centre of cell [0, 0].

    Deterministic (fixed seed). Roads 24-36 m wide at elevation exactly 0 are the drivable
    cells; terrain within about 40 m of a road centreline stays below 8 m (the UAV flies
    beside the road), and below 5 m within a road zone's radius + 25 m (the detour round
    it stays within the 70 m link).

    Generating it takes about a second, more than a whole plan's start-up should, so the
    result is kept in a cache folder (cache_dir()) under a key of the generator's own
    source: a changed generator never meets an old world.
    """
    if (isinstance(cell_size, bool) or not isinstance(cell_size, numbers.Real)
            or not (math.isfinite(cell_size) and cell_size > 0)):
        raise ValueError(f"cell_size must be finite and > 0, got {cell_size!r}")
    folder = cache_dir()
    path = None if folder is None else folder / f"paper-world-{_generator_key(float(cell_size))}.npz"
    if path is not None and path.is_file():
        try:
            world = World.load(path)
            _adopt_derived(world, path)
            world.source = {"kind": "builtin", "name": "paper", "cell_size": float(cell_size)}
            return world
        except (OSError, ValueError, KeyError):
            pass  # a damaged cache file: build anew and replace it
    world = _generate(float(cell_size))
    if path is not None:
        _store(world, path)
    return world


def cache_dir():
    """Where built-in worlds are kept: $AGPLAN_CACHE_DIR, else $XDG_CACHE_HOME/agplan, else
    ~/.cache/agplan; None (no cache) when AGPLAN_CACHE_DIR is "off" or "" ."""
    env = os.environ.get("AGPLAN_CACHE_DIR")
    if env is not None:
        return None if env in ("", "off") else Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "agplan"


# The derived grids the cache keeps too: computing them imports scipy.ndimage, which alone
# costs `agplan verify DIR` most of a second.
_DERIVED = ("edt_grid", "sdf_grid", "nofly_mask")


def store_in_cache(path: Path, write) -> None:
    """Write a cache file atomically: write(binary file) fills a temporary file beside
    `path`, which then replaces it. A cache that cannot be written is no error."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}-", suffix=path.suffix)
        try:
            with os.fdopen(fd, "wb") as f:
                write(f)
            os.replace(tmp, path)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
    except OSError:
        pass


def _generator_key(cell_size: float) -> str:
    from importlib.metadata import version
    h = hashlib.sha256()
    for mod in (__file__, grid_module.__file__):   # the generator and the World it builds
        h.update(Path(mod).read_bytes())
    h.update(repr((cell_size, np.__version__, version("scipy"))).encode())
    return h.hexdigest()[:16]


def _adopt_derived(world: World, path: Path) -> None:
    """The cached derived grids become the world's own (as its cached properties would
    compute them: the key covers grid.py and SciPy's version), read-only like those."""
    with np.load(path, allow_pickle=False) as z:
        derived = {k: np.ascontiguousarray(z[f"derived_{k}"]) for k in _DERIVED}
    for k, a in derived.items():
        if a.shape != world.shape:
            raise ValueError(f"{path}: cached {k} has shape {a.shape}, not {world.shape}")
        a.setflags(write=False)
        world.__dict__[k] = a   # where functools.cached_property keeps its value


def _store(world: World, path: Path) -> None:
    """Write the cache file atomically; a cache that cannot be written is no error."""
    def write(f):
        import io
        saved = io.BytesIO()
        world.save_to(saved)
        saved.seek(0)
        with np.load(saved, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        arrays.update({f"derived_{k}": getattr(world, k) for k in _DERIVED})
        np.savez(f, **arrays)
    store_in_cache(path, write)


def _generate(cell_size: float) -> World:
    rng = np.random.default_rng(SEED)
    cols = int(round(MAP_SIZE[0] / cell_size))
    rows = int(round(MAP_SIZE[1] / cell_size))
    if rows < 2 or cols < 2:
        raise ValueError(f"cell_size {cell_size!r} leaves a {rows} x {cols} grid on the "
                         f"{MAP_SIZE[0]:g} m x {MAP_SIZE[1]:g} m map; it needs at least 2 x 2")
    check_cells((rows, cols), f"cell_size {cell_size!r} gives a grid that")
    X1 = np.arange(cols) * cell_size
    Y1 = np.arange(rows) * cell_size
    X, Y = np.meshgrid(X1, Y1)
    cells = np.column_stack([X.ravel(), Y.ravel()])

    # Road mask: cells within a route's half-width of its centreline.
    road = np.zeros(rows * cols, dtype=bool)
    from scipy.spatial import cKDTree  # lazily: SciPy's import costs start-up time
    for name, (pts, hw, radius) in ROUTES.items():
        tree = cKDTree(route_centreline(name))
        d, _ = tree.query(cells, distance_upper_bound=hw + 1.0)
        road |= d <= hw
    road = road.reshape(rows, cols)
    # Distance (m) of every off-road cell centre from the road edge (about half a cell
    # outside the last road centre).
    from scipy import ndimage
    d_edge = np.maximum(ndimage.distance_transform_edt(~road) * cell_size - 0.5 * cell_size, 0.0)

    # Mountains: many high bumps (60-150 m, far above the UAV's 35 m ceiling).
    n_high = 90
    hc = np.column_stack([rng.uniform(-50, MAP_SIZE[0] + 50, n_high),
                          rng.uniform(-50, MAP_SIZE[1] + 50, n_high)])
    hh = rng.uniform(60.0, 150.0, n_high)
    hsx = rng.uniform(30.0, 70.0, n_high)
    hsy = hsx * rng.uniform(0.7, 1.4, n_high)
    high = _bumps(X1, Y1, hc, hh, hsx, hsy)

    # Low hills (15-30 m, peaks a UAV could top) between the roads and the mountains,
    # each in a hollow of the high field so that it stands as a peak of its own.
    low_c, tries = [], 0
    while len(low_c) < 8 and tries < 5000:
        tries += 1
        cx, cy = rng.uniform(40, MAP_SIZE[0] - 40), rng.uniform(40, MAP_SIZE[1] - 40)
        c, r = int(cx / cell_size), int(cy / cell_size)
        far = all(math.hypot(cx - a, cy - b) > 150.0 for a, b in low_c)
        clear = all(math.hypot(cx - a, cy - b) > zr + 60.0 for a, b, zr in ZONES)
        if 60.0 < d_edge[r, c] < 120.0 and far and clear:
            low_c.append((cx, cy))
    nl = len(low_c)
    hollow = np.ones_like(high)
    for cx, cy in low_c:
        gx = np.exp(-0.5 * ((X1 - cx) / 80.0) ** 4)
        gy = np.exp(-0.5 * ((Y1 - cy) / 80.0) ** 4)
        hollow *= 1.0 - np.outer(gy, gx)
    high *= hollow
    low_sigma = rng.uniform(18.0, 28.0, nl)
    low = _bumps(X1, Y1, low_c, rng.uniform(15.0, 28.0, nl), low_sigma, low_sigma)
    # Broad rolling ground so that no valley floor is perfectly flat.
    rolling = (4.0 + 3.0 * np.sin(X / 170.0 + 0.7) * np.sin(Y / 230.0 + 1.9)) * hollow

    # Shape near roads: a low shoulder (<= 5 m) over the first 25 m from the edge, the
    # mountains fading in beyond 30 m (so within 40 m of a centreline H stays < 8 m).
    shoulder = 5.0 * _smoothstep(d_edge / 25.0)
    fade = _smoothstep((d_edge - 30.0) / 70.0)
    # Around the road zones everything stays low: the UAV's detour flies there.
    keep = np.ones_like(X)
    for cx, cy, r in ZONES[:_ROAD_ZONES]:
        rho = np.hypot(X - cx, Y - cy)
        keep = np.minimum(keep, _smoothstep((rho - (r + 25.0)) / 50.0))
    # Soft cap: overlapping bumps would otherwise pile up far beyond 150 m.
    mountains = 150.0 * np.tanh((high + rolling) / 150.0)
    # The low hills stand 60-120 m from a road edge, where the fade is partial: they
    # fade in over a shorter distance so that they keep their 15-28 m.
    fade_low = _smoothstep((d_edge - 30.0) / 25.0)
    elev = shoulder * (0.5 + 0.5 * keep) + keep * (fade * mountains + fade_low * low)
    elev[road] = 0.0

    zones = [circle(cx, cy, r, 32) for cx, cy, r in ZONES]
    world = World(elev, road, cell_size, (0.0, 0.0), zones)
    # Recorded in result.json so that `agplan verify DIR` rebuilds the same world.
    world.source = {"kind": "builtin", "name": "paper", "cell_size": float(cell_size)}
    return world
