"""No-fly zones from GeoJSON polygons and roads from GeoJSON lines (shapely, extra `geo`).

Coordinates are taken in the DEM's CRS unless the file names its own with a top-level
"crs" member (the GeoJSON 2008 form, e.g. {"type": "name", "properties": {"name":
"urn:ogc:def:crs:OGC:1.3:CRS84"}} or "EPSG:4326"); then they are reprojected into the
DEM's CRS with pyproj. A file without that member whose coordinates all lie within
longitude/latitude range, read for a DEM in a projected CRS, is RFC 7946 GeoJSON (WGS84)
and reprojected too. Polygon holes are dropped: a zone is kept out of whole, which errs
on the safe side.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import List, Optional

import numpy as np

from ..model.fields import reads_file
from ..world import World

__all__ = ["read_nofly", "read_lines", "with_nofly", "file_crs"]


def file_crs(doc: dict) -> Optional[str]:
    """The CRS a GeoJSON document names in its "crs" member, or None."""
    c = doc.get("crs") if isinstance(doc, dict) else None
    if c is None:
        return None
    try:
        if c.get("type") == "name":
            return str(c["properties"]["name"])
        if c.get("type") == "EPSG":
            return f"EPSG:{int(c['properties']['code'])}"
    except (AttributeError, KeyError, TypeError, ValueError):
        pass
    raise ValueError(f"crs must be {{'type': 'name', 'properties': {{'name': ...}}}}, got {c!r}")


def _geometries(doc, where: str):
    t = doc.get("type") if isinstance(doc, dict) else None
    if t in ("FeatureCollection", "GeometryCollection"):
        key = "features" if t == "FeatureCollection" else "geometries"
        if not isinstance(doc.get(key) or [], list):
            raise ValueError(f"{where}.{key} must be a list, got {str(doc[key])[:80]!r}")
    if t == "FeatureCollection":
        for i, f in enumerate(doc.get("features") or []):
            yield from _geometries(f, f"{where}.features[{i}]")
    elif t == "Feature":
        g = doc.get("geometry")
        if g is not None:
            if not isinstance(g, dict):
                raise ValueError(f"{where}.geometry must be a GeoJSON geometry (an object), "
                                 f"got {str(g)[:80]!r}")
            yield where + ".geometry", g
    elif t == "GeometryCollection":
        for i, g in enumerate(doc.get("geometries") or []):
            if not isinstance(g, dict):
                raise ValueError(f"{where}.geometries[{i}] must be a GeoJSON geometry (an "
                                 f"object), got {str(g)[:80]!r}")
            yield f"{where}.geometries[{i}]", g
    elif t is not None:
        yield where, doc
    else:
        raise ValueError(f"{where}: not a GeoJSON object (no 'type'), got {str(doc)[:80]!r}")


def _read(path, dem_crs, what: str):
    """(the file's geometries as (where, dict), a transform into the DEM's CRS or None)."""
    try:
        import shapely  # noqa: F401
    except ImportError:
        raise ValueError(f"reading GeoJSON {what} needs the extra 'geo': "
                         f"pip install 'agplan[geo]'") from None
    path = Path(path)
    if not path.exists():
        raise ValueError(f"{what} file {str(path)!r} does not exist")
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not JSON ({e})") from None
    src_crs = file_crs(doc)
    geoms = list(_geometries(doc, path.name))
    if src_crs is None and dem_crs is not None and _looks_lonlat(geoms):
        # RFC 7946 GeoJSON has no crs member and is WGS84 by definition; in a projected
        # CRS such small numbers would sit within metres of its false origin.
        src_crs = "OGC:CRS84"
    transform = None
    if src_crs is not None:
        from pyproj import Transformer
        from .terrain import parse_crs
        if dem_crs is None:
            raise ValueError(f"{path}: the {what} are in {src_crs}, but the DEM has no CRS to "
                             f"reproject them into; give them in the DEM's coordinates")
        src, dem = parse_crs(src_crs, f"{path}"), parse_crs(dem_crs, "the DEM")
        if not src.equals(dem):
            transform = Transformer.from_crs(src, dem, always_xy=True).transform
    return geoms, transform


def _looks_lonlat(geoms) -> bool:
    vals = []

    def walk(c):
        if isinstance(c, (list, tuple)) and c and isinstance(c[0], (int, float)):
            vals.append(c[:2])
        elif isinstance(c, (list, tuple)):
            for e in c:
                walk(e)
    for _, g in geoms:
        walk(g.get("coordinates"))
    try:
        a = np.asarray(vals, dtype=float)
    except (TypeError, ValueError):
        return False   # malformed: let shapely name it
    return a.ndim == 2 and a.shape[1] == 2 and len(a) > 0 and bool(
        np.all(np.abs(a[:, 0]) <= 180) and np.all(np.abs(a[:, 1]) <= 90))


def _parts(where, g, kinds):
    from shapely.geometry import shape
    try:
        geom = shape(g)
    except Exception as e:   # shapely raises several types on malformed coordinates
        raise ValueError(f"{where}: malformed {g.get('type')} ({e})") from None
    return [p for p in getattr(geom, "geoms", [geom]) if p.geom_type in kinds]


def _vertices(where, coords, transform, least: int) -> np.ndarray:
    v = np.asarray(coords, dtype=float)
    if v.ndim != 2 or v.shape[1] < 2:
        raise ValueError(f"{where}: needs >= {least} vertices of [x, y], got {v.tolist()!r:.80}")
    v = v[:, :2]
    if transform is not None:
        x, y = transform(v[:, 0], v[:, 1])
        v = np.column_stack([x, y])
    if len(v) < least or not np.all(np.isfinite(v)):
        raise ValueError(f"{where}: needs >= {least} finite vertices, got {v.tolist()!r}")
    return v


@reads_file
def read_nofly(path, dem_crs: Optional[str] = None) -> List[np.ndarray]:
    """The exterior rings of every Polygon and MultiPolygon in a GeoJSON file, as (k, 2)
    vertex arrays in the DEM's CRS (`dem_crs`, WKT or any pyproj input; None: a local grid)."""
    geoms, transform = _read(path, dem_crs, "no-fly zones")
    polys: List[np.ndarray] = []
    for where, g in geoms:
        if g.get("type") not in ("Polygon", "MultiPolygon"):
            continue   # points and lines carry no area to keep out of
        for part in _parts(where, g, ("Polygon",)):
            polys.append(_vertices(where, part.exterior.coords[:-1], transform, 3))
    return polys


@reads_file
def read_lines(path, dem_crs: Optional[str] = None) -> List[np.ndarray]:
    """Every LineString and MultiLineString in a GeoJSON file (roads), as (k, 2) vertex
    arrays in the DEM's CRS, reprojected as read_nofly does."""
    geoms, transform = _read(path, dem_crs, "roads")
    lines = [_vertices(where, part.coords, transform, 2)
             for where, g in geoms if g.get("type") in ("LineString", "MultiLineString")
             for part in _parts(where, g, ("LineString",))]
    if not lines:
        raise ValueError(f"{path}: holds no LineString to take as a road")
    return lines


def with_nofly(world: World, polys) -> World:
    """`world` with `polys` added to its no-fly zones (CRS and source kept)."""
    w = World(world.elevation, world.drivable, world.cell_size, world.origin,
              list(world.nofly) + list(polys))
    w.crs = world.crs
    if hasattr(world, "source"):
        w.source = dict(world.source)
    return w
