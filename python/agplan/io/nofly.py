"""No-fly zones from GeoJSON polygons (shapely, extra `geo`).

Coordinates are taken in the DEM's CRS unless the file names its own with a top-level
"crs" member (the GeoJSON 2008 form, e.g. {"type": "name", "properties": {"name":
"urn:ogc:def:crs:OGC:1.3:CRS84"}} or "EPSG:4326"); then they are reprojected into the
DEM's CRS with pyproj. Polygon holes are dropped: a zone is kept out of whole, which errs
on the safe side.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import List, Optional

import numpy as np

from ..world import World

__all__ = ["read_nofly", "with_nofly", "file_crs"]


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
    if t == "FeatureCollection":
        for i, f in enumerate(doc.get("features") or []):
            yield from _geometries(f, f"{where}.features[{i}]")
    elif t == "Feature":
        if doc.get("geometry") is not None:
            yield where + ".geometry", doc["geometry"]
    elif t == "GeometryCollection":
        for i, g in enumerate(doc.get("geometries") or []):
            yield f"{where}.geometries[{i}]", g
    elif t is not None:
        yield where, doc
    else:
        raise ValueError(f"{where}: not a GeoJSON object (no 'type'), got {str(doc)[:80]!r}")


def read_nofly(path, dem_crs: Optional[str] = None) -> List[np.ndarray]:
    """The exterior rings of every Polygon and MultiPolygon in a GeoJSON file, as (k, 2)
    vertex arrays in the DEM's CRS (`dem_crs`, WKT or any pyproj input; None: a local grid)."""
    try:
        from shapely.geometry import shape
    except ImportError:
        raise ValueError("reading GeoJSON no-fly zones needs the extra 'geo': "
                         "pip install 'agplan[geo]'") from None
    path = Path(path)
    if not path.exists():
        raise ValueError(f"no-fly file {str(path)!r} does not exist")
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not JSON ({e})") from None
    src_crs = file_crs(doc)
    transform = None
    if src_crs is not None:
        from pyproj import CRS, Transformer
        if dem_crs is None:
            raise ValueError(f"{path}: the zones are in {src_crs}, but the DEM has no CRS to "
                             f"reproject them into; give the zones in the DEM's coordinates")
        if not CRS.from_user_input(src_crs).equals(CRS.from_user_input(dem_crs)):
            transform = Transformer.from_crs(src_crs, dem_crs, always_xy=True).transform
    polys: List[np.ndarray] = []
    for where, g in _geometries(doc, path.name):
        if g.get("type") not in ("Polygon", "MultiPolygon"):
            continue   # points and lines carry no area to keep out of
        try:
            geom = shape(g)
        except Exception as e:   # shapely raises several types on malformed coordinates
            raise ValueError(f"{where}: malformed {g.get('type')} ({e})") from None
        for part in getattr(geom, "geoms", [geom]):
            ring = np.asarray(part.exterior.coords, dtype=float)[:-1, :2]
            if transform is not None:
                x, y = transform(ring[:, 0], ring[:, 1])
                ring = np.column_stack([x, y])
            if len(ring) < 3 or not np.all(np.isfinite(ring)):
                raise ValueError(f"{where}: a polygon needs >= 3 finite vertices, got {ring.tolist()!r}")
            polys.append(ring)
    return polys


def with_nofly(world: World, polys) -> World:
    """`world` with `polys` added to its no-fly zones (CRS and source kept)."""
    w = World(world.elevation, world.drivable, world.cell_size, world.origin,
              list(world.nofly) + list(polys))
    w.crs = world.crs
    if hasattr(world, "source"):
        w.source = dict(world.source)
    return w
