"""Exact polygon geometry, vectorised over points (or segments) x polygon edges: distances
to the no-fly zones' boundaries, containment by the even-odd rule, signed distances and
segment crossings. The verifier judges no-fly zones with it, and the NLP's signed-distance
grid is built with it, so that both measure the polygons, not a grid of them."""
from __future__ import annotations

import math

import numpy as np

__all__ = ["polygon_distances", "signed_distance", "crossings", "segment_min_distance",
           "chord_points"]

_CHUNK = 2_000_000        # elements of a (points x edges) matrix computed at once


def _edges(polys):
    """All polygon edges as start A (E, 2), end B (E, 2) and the index of the first edge
    of each polygon (for reduceat). Polygons are implicitly closed."""
    A, B, starts, ids = [], [], [], []
    for j, p in enumerate(polys):
        p = np.asarray(p, dtype=float).reshape(-1, 2)
        if len(p) == 0:
            continue
        starts.append(sum(len(a) for a in A))
        A.append(p)
        B.append(np.roll(p, -1, axis=0))
        ids.append(j)
    if not A:
        return np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, int), []
    return np.concatenate(A), np.concatenate(B), np.array(starts), ids


def _chunks(m, e):
    step = max(1, _CHUNK // max(e, 1))
    for lo in range(0, m, step):
        yield slice(lo, min(m, lo + step))


def _point_segment_dist(P, A, B):
    """(M, E) distances of points P (M, 2) to segments A-B (E, 2)."""
    d = B - A
    L2 = np.einsum("ij,ij->i", d, d)
    rel = P[:, None, :] - A[None]
    t = np.einsum("mej,ej->me", rel, d) / np.where(L2 > 0, L2, 1.0)
    t = np.clip(t, 0.0, 1.0)
    diff = rel - t[..., None] * d[None]
    return np.sqrt(np.einsum("mej,mej->me", diff, diff))


def polygon_distances(P, polys):
    """For points P (M, 2): distance to each polygon's boundary (M, Z) and whether each
    polygon contains the point by the even-odd rule (M, Z)."""
    A, B, starts, ids = _edges(polys)
    M, Z = len(P), len(ids)
    dist = np.empty((M, Z))
    inside = np.empty((M, Z), dtype=bool)
    for sl in _chunks(M, len(A)):
        p = P[sl]
        dist[sl] = np.minimum.reduceat(_point_segment_dist(p, A, B), starts, axis=1)
        px, py = p[:, 0:1], p[:, 1:2]
        ax, ay, bx, by = A[:, 0], A[:, 1], B[:, 0], B[:, 1]
        straddle = (ay > py) != (by > py)
        with np.errstate(divide="ignore", invalid="ignore"):
            xcross = ax + (py - ay) * (bx - ax) / (by - ay)
        crosses = straddle & (px < xcross)
        inside[sl] = np.add.reduceat(crosses.astype(np.int64), starts, axis=1) % 2 == 1
    return dist, inside


def _near_distances(P, polys):
    """polygon_distances(P, polys) where it can matter to signed_distance: the distance of
    each point to the polygons that may be its nearest, and containment by the polygons
    whose bounding box holds it; inf and False elsewhere. Each value computed is the one
    polygon_distances computes (the same operations on the same numbers), at a fraction
    of the cost when the zones lie apart: a polygon farther from a point than the nearest
    zone's boundary is measured by its bounding box only."""
    P = np.asarray(P, dtype=float).reshape(-1, 2)
    ps = [q for q in (np.asarray(p, dtype=float).reshape(-1, 2) for p in polys) if len(q)]
    M, Z = len(P), len(ps)
    dist = np.full((M, Z), np.inf)
    inside = np.zeros((M, Z), dtype=bool)
    if Z == 0 or M == 0:
        return dist, inside
    lo = np.array([q.min(axis=0) for q in ps])
    hi = np.array([q.max(axis=0) for q in ps])
    # Each boundary point lies in its polygon's box: the distance to the box bounds the
    # distance to the boundary from below (0 inside the box).
    gap = np.maximum(lo[None] - P[:, None], 0.0) + np.maximum(P[:, None] - hi[None], 0.0)
    below = np.hypot(gap[..., 0], gap[..., 1])
    in_box = (gap == 0.0).all(axis=2)
    first = np.argmin(below, axis=1)   # the likely nearest: measured first, for all points

    def measure(j, rows):
        q = ps[j]
        A, B = q, np.roll(q, -1, axis=0)
        idx = np.flatnonzero(rows)
        for sl in _chunks(len(idx), len(A)):
            r = idx[sl]
            dist[r, j] = _point_segment_dist(P[r], A, B).min(axis=1)
            boxed = r[in_box[r, j]]
            if len(boxed):
                px, py = P[boxed, 0:1], P[boxed, 1:2]
                ax, ay, bx, by = A[:, 0], A[:, 1], B[:, 0], B[:, 1]
                straddle = (ay > py) != (by > py)
                with np.errstate(divide="ignore", invalid="ignore"):
                    xcross = ax + (py - ay) * (bx - ax) / (by - ay)
                inside[boxed, j] = (straddle & (px < xcross)).sum(axis=1) % 2 == 1

    for j in range(Z):
        measure(j, first == j)
    bound = dist[np.arange(M), first]
    # Every polygon whose box is within the nearest distance found (with room for
    # rounding) may be nearer, or hold the point: measured too.
    may = (below <= bound[:, None] * (1 + 1e-9) + 1e-9) & np.isinf(dist)
    for j in range(Z):
        if may[:, j].any():
            measure(j, may[:, j])
    return dist, inside


def signed_distance(P, polys, inside_world=None):
    """Signed distance (m) of points to the no-fly zones, negative inside. Outside every
    zone it is the exact distance to the union; inside, the depth below the boundary of
    the deepest containing zone. `inside_world` (World.in_nofly) decides the sign."""
    dist, inside = _near_distances(P, polys)
    if dist.shape[1] == 0:
        return np.full(len(P), np.inf)
    d_out = dist.min(axis=1)
    d_in = np.where(inside, dist, -np.inf).max(axis=1)
    d_in = np.where(np.isfinite(d_in), d_in, d_out)   # in per World only: depth ~ 0
    ins = inside.any(axis=1) if inside_world is None else inside_world
    return np.where(ins, -d_in, d_out)


def _orient(ax, ay, bx, by, cx, cy):
    """Cross product (b - a) x (c - a): > 0 if c is left of a->b."""
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


def crossings(P0, P1, polys):
    """Proper crossings of segments P0->P1 (S, 2) with polygon edges: list of
    (segment index, polygon index, parameter t along the segment)."""
    A, B, starts, ids = _edges(polys)
    if len(A) == 0:
        return []
    edge_poly = np.repeat(np.arange(len(ids)), np.diff(np.append(starts, len(A))))
    out = []
    for sl in _chunks(len(P0), len(A)):
        p0x, p0y = P0[sl, 0:1], P0[sl, 1:2]
        p1x, p1y = P1[sl, 0:1], P1[sl, 1:2]
        ax, ay, bx, by = A[:, 0], A[:, 1], B[:, 0], B[:, 1]
        o1 = _orient(ax, ay, bx, by, p0x, p0y)
        o2 = _orient(ax, ay, bx, by, p1x, p1y)
        o3 = _orient(p0x, p0y, p1x, p1y, ax, ay)
        o4 = _orient(p0x, p0y, p1x, p1y, bx, by)
        # Strictly opposite sides both ways: touching or running along an edge is contact
        # with the boundary, not entry; an entry through a vertex is caught by the next
        # edge or by the samples inside.
        hit = (o1 * o2 < 0) & (o3 * o4 < 0)
        si, ei = np.nonzero(hit)
        t = o1[si, ei] / (o1[si, ei] - o2[si, ei])
        out.extend(zip((si + sl.start).tolist(), edge_poly[ei].tolist(), t.tolist()))
    return out


def segment_min_distance(P0, P1, polys):
    """Exact minimum distance from the polyline P0->P1 to the zone boundaries, valid when
    no segment crosses an edge (then it is the least endpoint-to-segment distance)."""
    A, B, _, _ = _edges(polys)
    if len(A) == 0:
        return math.inf
    best = math.inf
    for sl in _chunks(len(P0), len(A)):
        d = min(_point_segment_dist(P0[sl], A, B).min(), _point_segment_dist(P1[sl], A, B).min(),
                _point_segment_dist(A, P0[sl], P1[sl]).min(),
                _point_segment_dist(B, P0[sl], P1[sl]).min())
        best = min(best, float(d))
    return best


def chord_points(P0, P1, polys):
    """For each segment that crosses a zone edge: the midpoints of the pieces between its
    crossings (segment index, point). A piece inside a zone has its midpoint inside, which
    then gives a depth however few samples fall in it."""
    hits = crossings(P0, P1, polys)
    if not hits:
        return np.zeros(0, int), np.zeros((0, 2)), np.zeros(0)
    by_seg = {}
    for s, _, t in hits:
        by_seg.setdefault(s, [0.0, 1.0]).append(t)
    segs, pts, fr = [], [], []
    for s, ts in sorted(by_seg.items()):
        ts = np.unique(ts)
        mids = (ts[:-1] + ts[1:]) / 2
        segs.extend([s] * len(mids))
        fr.extend(mids.tolist())
        pts.append(P0[s] + mids[:, None] * (P1[s] - P0[s]))
    return np.array(segs), np.concatenate(pts), np.array(fr)
