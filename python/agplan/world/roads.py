"""Road paths for the UGV: shortest paths on the grid of cells with enough clearance.

The graph has one node per cell whose EDT is at least clearance + margin and edges to its
8 neighbours; an edge costs its length times (1 + centre_weight / EDT), so the path keeps
to the middle of the road instead of hugging the inside of every bend. The cell path is
then smoothed (moving average) and resampled at about 1 m, falling back towards the cell
path wherever smoothing would cut a corner too close to the road edge.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["road_path", "road_paths", "road_heading", "path_heading", "resample", "moving_average",
           "smooth_within"]

# Neighbour offsets (d_row, d_col) of half the 8-neighbourhood; the graph is undirected.
_OFFSETS = ((0, 1), (1, 0), (1, 1), (1, -1))


def _fmt(p) -> str:
    return f"({float(p[0]):g}, {float(p[1]):g})"


def resample(path, spacing: float = 1.0) -> np.ndarray:
    """Points along the polyline `path` (k, 2) every `spacing` m of arc length; the first
    and last points are kept exactly."""
    P = np.asarray(path, dtype=float)
    seg = np.hypot(*np.diff(P, axis=0).T)
    keep = np.concatenate([[True], seg > 1e-12])   # drop repeated points
    P = P[keep]
    if len(P) < 2:
        return P.copy()
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(P, axis=0).T))])
    n = max(1, int(round(s[-1] / spacing)))
    t = np.linspace(0.0, s[-1], n + 1)
    return np.column_stack([np.interp(t, s, P[:, 0]), np.interp(t, s, P[:, 1])])


def moving_average(P, half: int, passes: int = 1) -> np.ndarray:
    """Centred moving average over 2*half+1 points with the ends fixed.

    The sequence is extended by point reflection about each end (2 p0 - p_k), which keeps
    the end points exactly where they are and a straight end straight.
    """
    P = np.asarray(P, dtype=float)
    if half < 1 or len(P) < 3:
        return P.copy()
    half = min(half, len(P) - 2)
    w = 2 * half + 1
    for _ in range(passes):
        front = 2.0 * P[0] - P[half:0:-1]
        back = 2.0 * P[-1] - P[-2:-half - 2:-1]
        ext = np.concatenate([front, P, back])
        c = np.cumsum(np.vstack([np.zeros((1,) + P.shape[1:]), ext]), axis=0)
        P = (c[w:] - c[:-w]) / w
    return P


def _cell_of(world, p):
    """(row, col) of the cell whose centre is nearest to p, or None outside the grid."""
    rows, cols = world.shape
    c = int(round((float(p[0]) - world.origin[0]) / world.cell_size))
    r = int(round((float(p[1]) - world.origin[1]) / world.cell_size))
    if 0 <= r < rows and 0 <= c < cols:
        return r, c
    return None


def _graph(edt, allowed, cell_size, centre_weight):
    from scipy import sparse  # lazily, as every SciPy module here: start-up time
    """Sparse undirected graph over the allowed cells (vectorised construction); `edt`
    is the (capped) clearance that the edge cost sees."""
    rows, cols = allowed.shape
    ids = np.full(allowed.shape, -1, dtype=np.int64)
    n = int(allowed.sum())
    ids[allowed] = np.arange(n)
    I, J, W = [], [], []
    for dr, dc in _OFFSETS:
        # Source cells whose neighbour at (dr, dc) is inside the grid.
        r0, r1 = 0, rows - dr
        c0, c1 = max(0, -dc), cols - max(0, dc)
        a = allowed[r0:r1, c0:c1] & allowed[r0 + dr:r1 + dr, c0 + dc:c1 + dc]
        if not a.any():
            continue
        length = cell_size * math.hypot(dr, dc)
        e = 0.5 * (edt[r0:r1, c0:c1][a] + edt[r0 + dr:r1 + dr, c0 + dc:c1 + dc][a])
        I.append(ids[r0:r1, c0:c1][a])
        J.append(ids[r0 + dr:r1 + dr, c0 + dc:c1 + dc][a])
        W.append(length * (1.0 + centre_weight / e))
    if not I:
        return ids, sparse.csr_matrix((n, n))
    I, J, W = np.concatenate(I), np.concatenate(J), np.concatenate(W)
    return ids, sparse.csr_matrix((W, (I, J)), shape=(n, n))


# The last road paths found: {key: (world, path)}. A plan asks for its road path more than
# once (its headings, its route, its seeds), and each search is a shortest path over every
# road cell; the world's grids are read-only, so a path found on a world stays its path.
_PATHS: dict = {}


def road_path(world, start_xy, goal_xy, clearance: float = 5.0, margin: float = 1.5,
              centre_weight: float = 20.0, centre_band_m: float = 4.0,
              spacing: float = 1.0, smooth_m: float = 10.0) -> np.ndarray:
    """Shortest road path (see _road_path), each found once per world and arguments."""
    try:
        key = (id(world), tuple(float(v) for v in np.asarray(start_xy, dtype=float)[:2]),
               tuple(float(v) for v in np.asarray(goal_xy, dtype=float)[:2]),
               float(clearance), float(margin), float(centre_weight), float(centre_band_m),
               float(spacing), float(smooth_m))
    except (TypeError, ValueError):
        key = None   # not numbers: _road_path says which
    hit = _PATHS.get(key)
    if hit is not None and hit[0] is world:
        return hit[1].copy()
    stored = None if key is None else _stored_path(world, key[1:])
    P = stored.load() if stored is not None and stored.is_file() else None
    if P is None:
        P = _road_path(world, start_xy, goal_xy, clearance, margin, centre_weight,
                       centre_band_m, spacing, smooth_m)
        if stored is not None:
            stored.save(P)
    if key is not None:
        if len(_PATHS) >= 4:
            _PATHS.clear()
        _PATHS[key] = (world, P.copy())
    return P


class _StoredPath:
    """A road path in the cache folder of the built-in worlds (worldgen.cache_dir()),
    named by a hash of everything it is found from: the world's clearance grid and cell
    layout, the arguments, and this file's source (a changed search never meets an old
    path). The search imports scipy.sparse and walks every road cell: most of a plan's
    preparation, the same for every run of an experiment."""

    def __init__(self, path):
        self.path = path

    def is_file(self) -> bool:
        return self.path.is_file()

    def load(self):
        try:
            P = np.load(self.path, allow_pickle=False)
        except (OSError, ValueError):
            return None   # damaged: found again, and stored anew
        return P if P.ndim == 2 and P.shape[1:] == (2,) and np.isfinite(P).all() else None

    def save(self, P) -> None:
        from .worldgen import store_in_cache
        store_in_cache(self.path, lambda f: np.save(f, np.asarray(P, dtype=float),
                                                    allow_pickle=False))


def _stored_path(world, args):
    """The _StoredPath of a road path on `world` with `args`; None without a cache folder
    (AGPLAN_CACHE_DIR=off) or for a world other than a built-in one (the cache holds what
    the paper's experiments and their like ask for, not every DEM's)."""
    import hashlib
    from pathlib import Path
    from .worldgen import cache_dir
    source = getattr(world, "source", None)
    if not (isinstance(source, dict) and source.get("kind") == "builtin"):
        return None
    folder = cache_dir()
    edt = getattr(world, "edt_grid", None)
    if folder is None or not isinstance(edt, np.ndarray):
        return None
    h = hashlib.sha256(Path(__file__).read_bytes())
    h.update(repr((edt.shape, str(edt.dtype), float(world.cell_size),
                   tuple(float(v) for v in world.origin), args)).encode())
    h.update(np.ascontiguousarray(edt).tobytes())
    return _StoredPath(Path(folder) / "road-paths" / f"{h.hexdigest()[:24]}.npy")


def _road_path(world, start_xy, goal_xy, clearance: float = 5.0, margin: float = 1.5,
               centre_weight: float = 20.0, centre_band_m: float = 4.0,
               spacing: float = 1.0, smooth_m: float = 10.0) -> np.ndarray:
    """Shortest road path (k, 2) from start_xy to goal_xy over cells with
    EDT >= clearance + margin, smoothed and resampled every `spacing` m.

    Edge cost: length * (1 + centre_weight / min(EDT, clearance + margin + centre_band_m)).
    The cap makes the middle of a wide road one flat corridor, so a start off the exact
    centre line does not send the path diagonally across the road.

    The first and last points are start_xy and goal_xy exactly. Every point's nearest
    cell has EDT >= clearance + margin and its bilinear EDT is >= clearance + margin / 2
    (smoothing gives way to the cell path where it would not be). Raises ValueError
    naming the point when the start or the goal is not on such a cell, or when no path
    joins them.
    """
    need = float(clearance) + float(margin)
    start = np.asarray(start_xy, dtype=float)[:2]
    goal = np.asarray(goal_xy, dtype=float)[:2]
    edt = world.edt_grid
    allowed = edt >= need
    cells = []
    for what, p in (("start", start), ("goal", goal)):
        if not np.all(np.isfinite(p)):
            raise ValueError(f"road_path: {what} {p.tolist()} must be finite")
        rc = _cell_of(world, p)
        if rc is None:
            raise ValueError(f"road_path: {what} {_fmt(p)} is outside the map {world.bounds}")
        if not allowed[rc]:
            raise ValueError(f"road_path: {what} {_fmt(p)} is not on a road cell with EDT >= "
                             f"{need:g} m (its cell [{rc[0]}, {rc[1]}] has EDT {edt[rc]:.2f} m)")
        cells.append(rc)

    ids, graph = _graph(np.minimum(edt, need + centre_band_m), allowed, world.cell_size,
                        centre_weight)
    s_id, g_id = ids[cells[0]], ids[cells[1]]
    if s_id == g_id:
        chain = [s_id]
    else:
        from scipy.sparse.csgraph import dijkstra
        dist, pred = dijkstra(graph, directed=False, indices=s_id, return_predecessors=True)
        if not np.isfinite(dist[g_id]):
            raise ValueError(f"road_path: no road with EDT >= {need:g} m joins start "
                             f"{_fmt(start)} to goal {_fmt(goal)}")
        chain = [g_id]
        while chain[-1] != s_id:
            chain.append(pred[chain[-1]])
        chain.reverse()
    rr, cc = np.nonzero(allowed)            # node k is the k-th allowed cell, row-major
    idx = np.asarray(chain)
    centres = np.column_stack([world.origin[0] + cc[idx] * world.cell_size,
                               world.origin[1] + rr[idx] * world.cell_size])
    raw = resample(np.vstack([start, centres, goal]), spacing)
    if len(raw) < 3:
        return raw
    return smooth_within(world, raw, allowed, clearance + 0.5 * margin,
                          max(1, int(round(smooth_m / spacing))), spacing)


def smooth_within(world, raw, allowed, min_edt, half, spacing):
    """Smooth `raw` (resampled cell path) by a 3-pass moving average, keeping each point
    on an allowed cell with bilinear EDT >= min_edt; where smoothing breaks that, blend
    back towards the raw path (alpha -> 0) with a smooth taper."""
    sm = moving_average(raw, half, passes=3)
    alpha = np.ones(len(raw))

    def bad_points(P):
        rows, cols = world.shape
        c = np.clip(np.rint((P[:, 0] - world.origin[0]) / world.cell_size), 0, cols - 1).astype(int)
        r = np.clip(np.rint((P[:, 1] - world.origin[1]) / world.cell_size), 0, rows - 1).astype(int)
        return ~allowed[r, c] | (world.clearance(P[:, 0], P[:, 1]) < min_edt)

    raw_bad = bad_points(raw)               # the cell path itself may graze the bound
    for _ in range(30):
        P = raw + alpha[:, None] * (sm - raw)
        bad = bad_points(P) & ~raw_bad
        if not bad.any():
            break
        # Zero alpha around each bad point, then taper so the blend stays smooth.
        hit = np.convolve(bad.astype(float), np.ones(2 * half + 1), mode="same") > 0
        a = np.where(hit, 0.0, alpha)
        a = moving_average(a[:, None], half, passes=2)[:, 0]
        alpha = np.minimum(alpha, np.clip(a, 0.0, 1.0))
    else:
        alpha[bad_points(raw + alpha[:, None] * (sm - raw))] = 0.0
    P = raw + alpha[:, None] * (sm - raw)
    out = resample(P, spacing)
    out[0], out[-1] = raw[0], raw[-1]
    return out


def path_heading(path, lookahead_m: float = 6.0) -> float:
    """Direction (rad) of a polyline at its start, over its first `lookahead_m` metres."""
    P = np.asarray(path, dtype=float)
    if len(P) < 2:
        raise ValueError("path_heading: a path of one point has no direction")
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(P, axis=0).T))])
    k = min(int(np.searchsorted(s, min(lookahead_m, s[-1]))), len(P) - 1)
    d = P[k] - P[0]
    return float(math.atan2(d[1], d[0]))


def road_heading(world, start_xy, goal_xy, clearance: float = 5.0, margin: float = 1.5,
                 lookahead_m: float = 6.0) -> float:
    """Direction (rad, x axis = 0, counter-clockwise) of the road path at its start,
    taken over its first `lookahead_m` metres."""
    P = road_path(world, start_xy, goal_xy, clearance, margin)
    if len(P) < 2:
        raise ValueError(f"road_heading: start {_fmt(start_xy)} and goal {_fmt(goal_xy)} "
                         f"coincide, the road has no direction there")
    return path_heading(P, lookahead_m)



def road_paths(world, start_xy, goal_xy, clearance: float = 5.0, length_factor: float = 1.3,
               max_paths: int = 3, margin: float = 1.5, centre_weight: float = 20.0,
               centre_band_m: float = 4.0, spacing: float = 1.0,
               smooth_m: float = 10.0) -> list:
    """Road paths from start_xy to goal_xy that go different ways round the obstacles (the
    shortest, road_path's exactly, first), each of a cost at most `length_factor` times
    the shortest's, cheapest first, at most `max_paths` in all; smoothed and resampled as
    road_path's.

    Two paths go the same way when the loop they close encloses no island of ground the
    UGV cannot drive (an undrivable area that does not reach the map's edge): their
    signature, the parity of the loop round each island, is the same. With no island
    (a road network that is a tree) there is one path. An alternative is a via path, the
    shortest path to a cell and on from it to the goal, through a plateau: a stretch on
    both shortest-path trees (the start's and the goal's), which leaves out the via paths
    that run into a dead end and back. Raises ValueError as road_path does."""
    factor = float(length_factor)
    if not (math.isfinite(factor) and factor >= 1.0):
        raise ValueError(f"road_paths: length_factor must be a number >= 1, got {length_factor!r}")
    if int(max_paths) < 1:
        raise ValueError(f"road_paths: max_paths must be >= 1, got {max_paths!r}")
    first = road_path(world, start_xy, goal_xy, clearance, margin, centre_weight,
                      centre_band_m, spacing, smooth_m)
    need = float(clearance) + float(margin)
    allowed = world.edt_grid >= need
    islands = _islands(world, allowed) if int(max_paths) > 1 and len(first) >= 3 else None
    if islands is None or not len(islands):
        return [first]
    ids, graph = _graph(np.minimum(world.edt_grid, need + centre_band_m), allowed,
                        world.cell_size, centre_weight)
    s_id = ids[_cell_of(world, start_xy)]
    g_id = ids[_cell_of(world, goal_xy)]
    from scipy import sparse
    from scipy.sparse import csgraph
    dist, pred = csgraph.dijkstra(graph, directed=False, indices=[s_id, g_id],
                                  return_predecessors=True)
    via = dist[0] + dist[1]
    # Plateau edges u - v: v is u's parent towards the start and u is v's towards the goal.
    u = np.flatnonzero(pred[0] >= 0)
    v = pred[0, u]
    on = pred[1, v] == u
    u, v = u[on], v[on]
    n = graph.shape[0]
    _, label = csgraph.connected_components(
        sparse.csr_matrix((np.ones(len(u)), (u, v)), shape=(n, n)), directed=False)
    cand = np.unique(np.concatenate([u, v]))
    cand = cand[via[cand] <= factor * dist[0, g_id] + 1e-9]
    # One cell per plateau (each of its cells has the same via path), cheapest first.
    order = cand[np.argsort(via[cand], kind="stable")]
    _, first_of = np.unique(label[order], return_index=True)
    reps = order[np.sort(first_of)]
    rr, cc = np.nonzero(allowed)            # node k is the k-th allowed cell, row-major
    start = np.asarray(start_xy, dtype=float)[:2]
    goal = np.asarray(goal_xy, dtype=float)[:2]
    paths, seen = [first], {_signature(first, first, islands)}
    for r in reps[:_MAX_PLATEAUS]:
        if len(paths) >= int(max_paths):
            break
        to_start, to_goal = _chain(pred[0], r, s_id), _chain(pred[1], r, g_id)
        if len(set(to_start) & set(to_goal)) > 1:
            continue   # into a dead end and back out
        idx = np.asarray(to_start[::-1] + to_goal[1:])
        cells = np.column_stack([world.origin[0] + cc[idx] * world.cell_size,
                                 world.origin[1] + rr[idx] * world.cell_size])
        sig = _signature(np.vstack([start, cells, goal]), first, islands)
        if sig in seen:
            continue
        seen.add(sig)
        raw = resample(np.vstack([start, cells, goal]), spacing)
        paths.append(smooth_within(world, raw, allowed, clearance + 0.5 * margin,
                                   max(1, int(round(smooth_m / spacing))), spacing))
    return paths


# How many plateaus road_paths tries, cheapest first, before it stops looking.
_MAX_PLATEAUS = 400


def _islands(world, allowed) -> np.ndarray:
    """(k, 2): a point in each island of cells the road graph leaves out that does not
    reach the map's edge (8-connected: a diagonal step of a path cannot pass through one)."""
    from scipy import ndimage
    lab, count = ndimage.label(~allowed, structure=np.ones((3, 3), dtype=int))
    if count == 0:
        return np.zeros((0, 2))
    edge = np.unique(np.concatenate([lab[0], lab[-1], lab[:, 0], lab[:, -1]]))
    inner = np.setdiff1d(np.arange(1, count + 1), edge)
    if not len(inner):
        return np.zeros((0, 2))
    flat = lab.ravel()
    order = np.argsort(flat, kind="stable")
    first = order[np.searchsorted(flat[order], inner)]
    r, c = np.unravel_index(first, lab.shape)
    return np.column_stack([world.origin[0] + c * world.cell_size,
                            world.origin[1] + r * world.cell_size])


def _signature(path, reference, islands) -> bytes:
    """Which islands the loop of `path` and `reference` (same ends) goes round an odd
    number of times (the even-odd rule, all the loop's edges at once per island)."""
    A = np.vstack([np.asarray(path, float), np.asarray(reference, float)[::-1]])
    B = np.roll(A, -1, axis=0)
    inside = np.zeros(len(islands), dtype=bool)
    for k, (x, y) in enumerate(islands):
        straddle = (A[:, 1] > y) != (B[:, 1] > y)
        a, b = A[straddle], B[straddle]
        xc = a[:, 0] + (y - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
        inside[k] = np.count_nonzero(x < xc) % 2 == 1
    return np.packbits(inside).tobytes()


def _chain(pred_row, frm: int, to: int) -> list:
    """Node ids from `frm` along the predecessor tree `pred_row` to its root `to`."""
    out = [int(frm)]
    while out[-1] != to:
        out.append(int(pred_row[out[-1]]))
    return out
