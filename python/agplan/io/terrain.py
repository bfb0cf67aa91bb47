"""Real terrain in: ESRI ASCII grids, GeoTIFF (rasterio, extra `geo`) and agplan's own
world .npz, turned into a World whose drivable mask comes from the slope.

Grid convention of World: row 0 is the southern row, `origin` is the centre of the
south-western cell, cells are square. Files that store the northern row first (ESRI
ASCII, most GeoTIFFs) are flipped on reading, so elevations keep their exact values and
every cell keeps its exact centre coordinates.

Nodata policy (`nodata=`):
- "obstacle" (default): nodata cells are not drivable, and their elevation is set to the
  highest valid elevation of the grid, so the UAV cannot descend onto unknown ground
  either (the vertical clearance is measured against it).
- "error": ValueError naming the first nodata cell (row counted from the north, as in the
  file).

Planning needs metres: a DEM in a geographic CRS (degrees) is refused with a message that
says how to reproject it, unless read_dem is asked to resample a WGS84 one to a UTM zone
(`utm_cell`); `to_utm` does that for any grid given in longitude/latitude.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Tuple

import numpy as np

from ..model.fields import checked, one_of, reads_file
from ..world import World
from ..world.grid import check_cells

__all__ = ["Terrain", "read_terrain", "read_asc", "read_geotiff", "read_dem", "terrain_world",
           "road_mask_from_lines", "slope_deg", "DEFAULT_MAX_SLOPE_DEG", "NODATA_POLICIES", "load_source", "to_utm",
           "utm_epsg"]

DEFAULT_MAX_SLOPE_DEG = 15.0
NODATA_POLICIES = ("obstacle", "error")
_GEO_HINT = ("reproject it to a projected CRS in metres first, e.g. "
             "`gdalwarp -t_srs EPSG:326NN -tr 10 10 -r bilinear in.tif out.tif` (UTM zone NN "
             "north; 327NN south), or let agplan resample it: --utm CELL_M (utm_cell=)")


@dataclass
class Terrain:
    """An elevation grid as read: south-first rows, square cells, `origin` the centre of
    cell [0, 0], `valid` False on nodata cells, `crs` as WKT (None when the file has none)."""
    elevation: np.ndarray
    valid: np.ndarray
    cell_size: float
    origin: Tuple[float, float]
    crs: Optional[str] = None
    path: Optional[str] = None


def _need_geo(what: str):
    raise ValueError(f"{what} needs the extra 'geo': pip install 'agplan[geo]'")


# ---------------------------------------------------------------------------- ESRI ASCII
_ASC_KEYS = ("ncols", "nrows", "xllcorner", "xllcenter", "yllcorner", "yllcenter",
             "cellsize", "dx", "dy", "nodata_value")


@reads_file
def read_asc(path) -> Terrain:
    """An ESRI ASCII grid: header (ncols, nrows, xllcorner|xllcenter, yllcorner|yllcenter,
    cellsize, optional NODATA_value), then nrows rows of ncols values, northern row first."""
    path = Path(path)
    with open(path) as fh:
        lines = fh.read().splitlines()
    head = {}
    i = 0
    while i < len(lines):
        parts = lines[i].split()
        if not parts:
            i += 1
            continue
        key = parts[0].lower()
        if key not in _ASC_KEYS:
            break
        if len(parts) != 2:
            raise ValueError(f"{path}: header line {i + 1} must be 'KEY VALUE', got {lines[i]!r}")
        try:
            head[key] = float(parts[1])
        except ValueError:
            raise ValueError(f"{path}: header {parts[0]} must be a number, got {parts[1]!r}") from None
        i += 1
    for k in ("ncols", "nrows"):
        if k not in head:
            raise ValueError(f"{path}: header lacks {k}")
        if head[k] != int(head[k]) or head[k] < 2:
            raise ValueError(f"{path}: {k} must be an integer >= 2, got {head[k]:g}")
    if "cellsize" in head:
        cs = head["cellsize"]
    elif "dx" in head and "dy" in head:
        if head["dx"] != head["dy"]:
            raise ValueError(f"{path}: cells must be square, got dx {head['dx']:g} and dy "
                             f"{head['dy']:g}; resample it to square cells first")
        cs = head["dx"]
    else:
        raise ValueError(f"{path}: header lacks cellsize")
    if not (math.isfinite(cs) and cs > 0):
        raise ValueError(f"{path}: cellsize must be finite and > 0, got {cs:g}")
    origin = []
    for axis in ("x", "y"):
        corner, centre = f"{axis}llcorner", f"{axis}llcenter"
        if (corner in head) == (centre in head):
            raise ValueError(f"{path}: header needs exactly one of {corner} and {centre}")
        # A corner is the outer edge of the south-western cell, half a cell off its centre.
        origin.append(head[corner] + 0.5 * cs if corner in head else head[centre])
    ncols, nrows = int(head["ncols"]), int(head["nrows"])
    try:
        values = np.array(" ".join(lines[i:]).split(), dtype=float)
    except ValueError as e:
        raise ValueError(f"{path}: grid values must be numbers ({e})") from None
    if values.size != nrows * ncols:
        raise ValueError(f"{path}: expected nrows x ncols = {nrows} x {ncols} = {nrows * ncols} "
                         f"values, got {values.size}")
    north_first = values.reshape(nrows, ncols)
    valid = np.isfinite(north_first)
    if "nodata_value" in head:
        valid &= north_first != head["nodata_value"]
    crs = None
    prj = path.with_suffix(".prj")
    if prj.exists():
        crs = prj.read_text().strip() or None
    return Terrain(np.flipud(north_first).copy(), np.flipud(valid).copy(), float(cs),
                   (float(origin[0]), float(origin[1])), crs, str(path))


# ---------------------------------------------------------------------------- GeoTIFF
@reads_file
def read_geotiff(path, band: int = 1) -> Terrain:
    """A single-band raster rasterio can open (GeoTIFF and the other GDAL formats), north-up
    with square cells."""
    try:
        import rasterio
    except ImportError:
        _need_geo("reading GeoTIFF")
    path = Path(path)
    try:
        src = rasterio.open(path)
    except rasterio.errors.RasterioError as e:
        raise ValueError(f"{path}: cannot read it as a raster ({e})") from None
    with src:
        if not (1 <= band <= src.count):
            raise ValueError(f"band must be in 1..{src.count}, got {band!r}")
        t = src.transform
        if t.b != 0 or t.d != 0:
            raise ValueError(f"{path}: the raster is rotated (transform {tuple(t)[:6]}); "
                             f"warp it north-up first (gdalwarp)")
        if abs(t.a) != abs(t.e):
            raise ValueError(f"{path}: cells must be square, got {abs(t.a):g} x {abs(t.e):g}; "
                             f"resample it first (gdalwarp -tr SIZE SIZE)")
        # Before reading it: a damaged header can claim any size.
        check_cells((src.height, src.width), str(path))
        try:
            data = src.read(band, masked=True)
            crs = src.crs.to_wkt() if src.crs else None
        except rasterio.errors.RasterioError as e:
            # A header that reads with data that does not (a damaged or cut-off file).
            raise ValueError(f"{path}: the raster's data cannot be read ({e})") from None
        elev = np.asarray(data.data, dtype=float)
        valid = ~np.ma.getmaskarray(data) & np.isfinite(elev)
        nrows, ncols = elev.shape
    cs = abs(t.a)
    # Centres of the first and last columns/rows from the affine transform.
    x0 = t.c + 0.5 * t.a if t.a > 0 else t.c + (ncols - 0.5) * t.a
    if t.e < 0:   # northern row first: flip to south-first
        elev, valid = np.flipud(elev), np.flipud(valid)
        y0 = t.f + (nrows - 0.5) * t.e
    else:
        y0 = t.f + 0.5 * t.e
    if t.a < 0:
        elev, valid = np.fliplr(elev), np.fliplr(valid)
    return Terrain(np.ascontiguousarray(elev), np.ascontiguousarray(valid), float(cs),
                   (float(x0), float(y0)), crs, str(path))


def parse_crs(text, where: str):
    """The pyproj CRS of `text` (WKT, "EPSG:N", ...); ValueError naming `where` (the file
    it comes from) when pyproj cannot read it."""
    try:
        from pyproj import CRS
        from pyproj.exceptions import CRSError
    except ImportError:
        _need_geo("checking a CRS")
    try:
        return CRS.from_user_input(text)
    except CRSError as e:
        shown = str(text) if len(str(text)) <= 80 else str(text)[:77] + "..."
        raise ValueError(f"{where}: crs {shown!r} is not a CRS pyproj can read ({e})") from None


def _check_crs(terrain: Terrain) -> None:
    if terrain.crs is None:
        return   # a local grid: its coordinates are taken as metres
    where = terrain.path or "the DEM"
    crs = parse_crs(terrain.crs, where)
    if crs.is_geographic:
        raise ValueError(f"{where}: its CRS {crs.name!r} is geographic (degrees); planning "
                         f"needs metres: {_GEO_HINT}")
    units = {ax.unit_name for ax in crs.axis_info if ax.direction in ("east", "north")}
    if not units or not units <= {"metre", "meter"}:
        raise ValueError(f"{where}: its CRS {crs.name!r} has units {sorted(units)}, planning "
                         f"needs metres: {_GEO_HINT}")


# ---------------------------------------------------------------------------- any file
def read_terrain(path) -> Terrain:
    """Dispatch on the suffix: .asc, else a raster for rasterio (.tif, .tiff, ...)."""
    path = Path(path)
    if not path.exists():
        raise ValueError(f"DEM file {str(path)!r} does not exist")
    if path.suffix.lower() == ".asc":
        return read_asc(path)
    return read_geotiff(path)


def slope_deg(elevation, cell_size: float) -> np.ndarray:
    """Terrain slope (degrees) at each cell by central differences (one-sided at the edges)."""
    gy, gx = np.gradient(np.asarray(elevation, dtype=float), float(cell_size))
    return np.degrees(np.arctan(np.hypot(gx, gy)))


def terrain_world(terrain: Terrain, *, max_slope_deg: float = DEFAULT_MAX_SLOPE_DEG,
                  road_mask=None, nodata: str = "obstacle", nofly=()) -> World:
    """The World on `terrain`: drivable where the slope is below `max_slope_deg` (and, with
    `road_mask`, a boolean grid of the terrain's shape and row order, where it is True),
    nodata handled by `nodata` (module docstring)."""
    one_of("nodata", nodata, NODATA_POLICIES)
    max_slope_deg = checked("max_slope_deg", max_slope_deg, "number", above=0, below=90)
    _check_crs(terrain)
    elev = np.array(terrain.elevation, dtype=float)
    valid = np.asarray(terrain.valid, dtype=bool)
    if not valid.any():
        raise ValueError(f"{terrain.path or 'the DEM'}: every cell is nodata")
    if not valid.all():
        if nodata == "error":
            r, c = np.argwhere(~valid)[-1]   # the last south-first row is the first in the file
            raise ValueError(f"{terrain.path or 'the DEM'}: nodata at row {elev.shape[0] - 1 - r} "
                             f"(from the north), column {c}; {int((~valid).sum())} nodata cells "
                             f"(nodata='obstacle' makes them obstacles)")
        elev[~valid] = elev[valid].max()
    drivable = valid & (slope_deg(elev, terrain.cell_size) < max_slope_deg)
    # A cell next to nodata has a slope computed from the filled value: not drivable either.
    if not valid.all():
        from scipy import ndimage
        drivable &= ~ndimage.binary_dilation(~valid, structure=np.ones((3, 3), bool))
    if road_mask is not None:
        rm = np.asarray(road_mask)
        if rm.shape != elev.shape:
            raise ValueError(f"road_mask must have the DEM's shape {elev.shape}, got {rm.shape}")
        drivable &= rm.astype(bool)
    w = World(elev, drivable, terrain.cell_size, terrain.origin, nofly)
    w.crs = terrain.crs
    return w


def _is_geographic(terrain: Terrain) -> bool:
    if terrain.crs is None:
        return False
    return parse_crs(terrain.crs, terrain.path or "the DEM").is_geographic


def _reprojected(terrain: Terrain, utm_cell: float) -> Terrain:
    """A geographic terrain resampled onto `utm_cell` metres in its centre's UTM zone."""
    from pyproj import CRS
    if CRS.from_user_input(terrain.crs).to_epsg() != 4326:
        raise ValueError(f"{terrain.path}: utm_cell reprojects WGS84 (EPSG:4326) DEMs only; "
                         f"{_GEO_HINT}")
    rows, cols = terrain.elevation.shape
    lon = terrain.origin[0] + np.arange(cols) * terrain.cell_size
    lat = terrain.origin[1] + np.arange(rows) * terrain.cell_size
    elev = np.where(terrain.valid, terrain.elevation, np.nan)   # nodata stays nodata
    t = to_utm(elev, lon, lat, utm_cell)
    t.path = terrain.path
    return t


def road_mask_from_lines(world: World, lines, width_m: float) -> np.ndarray:
    """Cells whose centre lies within width_m / 2 of any of the lines ((k, 2) arrays)."""
    import shapely
    width_m = checked("road_width_m", width_m, "number", above=0, finite=True)
    roads = shapely.MultiLineString([np.asarray(v, dtype=float) for v in lines])
    X, Y = world.cell_centres()
    near = shapely.dwithin(shapely.points(X.ravel(), Y.ravel()), roads, width_m / 2)
    return near.reshape(world.shape)


def read_dem(path, *, max_slope_deg: float = DEFAULT_MAX_SLOPE_DEG, road_mask=None,
             road_width_m: float = 8.0, nodata: str = "obstacle", nofly=None,
             utm_cell: Optional[float] = None) -> World:
    """A World from a DEM file (.asc, GeoTIFF) or a world .npz (`agplan world --save`;
    taken as saved: its drivable mask is kept).

    `road_mask` is a boolean grid or a raster file on the DEM's grid (nonzero = road), or
    a GeoJSON file of lines buffered to `road_width_m`; `nofly` a GeoJSON file of polygons;
    `utm_cell` (metres) resamples a WGS84 DEM onto that grid in its UTM zone instead of
    refusing it."""
    path = Path(path)
    max_slope_deg = checked("max_slope_deg", max_slope_deg, "number", above=0, below=90)
    road_width_m = checked("road_width_m", road_width_m, "number", above=0, finite=True)
    utm_cell = checked("utm_cell", utm_cell, "number", above=0, finite=True, optional=True)
    src = {"kind": "dem", "path": str(path.resolve()), "max_slope_deg": max_slope_deg,
           "nodata": nodata}
    if path.suffix.lower() == ".npz":
        if not path.exists():
            raise ValueError(f"world file {str(path)!r} does not exist")
        w = World.load(path)
        src = dict(w.source)
    else:
        dem = read_terrain(path)
        if utm_cell is not None and _is_geographic(dem):
            dem = _reprojected(dem, float(utm_cell))
            src["utm_cell"] = float(utm_cell)
        lines = None
        mask = road_mask
        if isinstance(road_mask, (str, Path)):
            src["road_mask"] = str(Path(road_mask).resolve())
            if Path(road_mask).suffix.lower() in (".geojson", ".json"):
                from .nofly import read_lines
                lines, mask = read_lines(road_mask, dem.crs), None
                src["road_width_m"] = float(road_width_m)
            else:
                rt = read_terrain(road_mask)
                if rt.elevation.shape != dem.elevation.shape or rt.origin != dem.origin \
                        or rt.cell_size != dem.cell_size:
                    raise ValueError(
                        f"road_mask {str(road_mask)!r} must lie on the DEM's grid "
                        f"({dem.elevation.shape} cells of {dem.cell_size:g} at {dem.origin}), "
                        f"got {rt.elevation.shape} of {rt.cell_size:g} at {rt.origin}")
                mask = rt.valid & (rt.elevation != 0)
        elif road_mask is not None:
            src["road_mask"] = "array"
        w = terrain_world(dem, max_slope_deg=max_slope_deg, road_mask=mask, nodata=nodata)
        if lines is not None:
            w = terrain_world(dem, max_slope_deg=max_slope_deg, nodata=nodata,
                              road_mask=road_mask_from_lines(w, lines, road_width_m))
    if nofly is not None:
        from .nofly import read_nofly, with_nofly
        w = with_nofly(w, read_nofly(nofly, getattr(w, "crs", None)))
        src["nofly"] = str(Path(nofly).resolve())
    w.source = src
    return w


def load_source(src: dict) -> World:
    """Rebuild the world a result records as {"kind": "dem", ...} (read_dem's `source`)."""
    if src.get("road_mask") == "array":
        raise ValueError("the result was planned with a road mask given as an array; save that "
                         "world (World.save) and pass it with --world FILE.npz")
    return read_dem(src["path"], max_slope_deg=src.get("max_slope_deg", DEFAULT_MAX_SLOPE_DEG),
                    road_mask=src.get("road_mask"), road_width_m=src.get("road_width_m", 8.0),
                    nodata=src.get("nodata", "obstacle"), nofly=src.get("nofly"),
                    utm_cell=src.get("utm_cell"))


# ---------------------------------------------------------------------------- reprojection
def utm_epsg(lon: float, lat: float) -> int:
    """EPSG code of the WGS84 UTM zone holding (lon, lat)."""
    zone = int((lon + 180.0) // 6.0) % 60 + 1
    return (32600 if lat >= 0 else 32700) + zone


def to_utm(elevation, lon, lat, cell_size: float, epsg: Optional[int] = None) -> Terrain:
    """Resample a grid given at longitudes `lon` (ncols, increasing) and latitudes `lat`
    (nrows, either order) onto a square `cell_size` grid in a UTM zone (default: the
    centre's), bilinearly; cells whose centre falls outside the source grid are nodata."""
    try:
        from pyproj import CRS, Transformer
    except ImportError:
        _need_geo("reprojecting a DEM")
    from scipy.interpolate import RegularGridInterpolator
    elev = np.asarray(elevation, dtype=float)
    lon = np.asarray(lon, dtype=float)
    lat = np.asarray(lat, dtype=float)
    if elev.shape != (lat.size, lon.size):
        raise ValueError(f"elevation must have shape (len(lat), len(lon)) = {(lat.size, lon.size)}, "
                         f"got {elev.shape}")
    cell_size = checked("cell_size", cell_size, "number", above=0, finite=True)
    if lat[0] > lat[-1]:
        lat, elev = lat[::-1], elev[::-1]
    if epsg is None:
        epsg = utm_epsg(float(lon.mean()), float(lat.mean()))
    fwd = Transformer.from_crs("EPSG:4326", f"EPSG:{epsg}", always_xy=True)
    inv = Transformer.from_crs(f"EPSG:{epsg}", "EPSG:4326", always_xy=True)
    LON, LAT = np.meshgrid(lon, lat)
    ex, ey = fwd.transform(LON[[0, -1]].ravel().tolist() + LON[:, 0].tolist() + LON[:, -1].tolist(),
                           LAT[[0, -1]].ravel().tolist() + LAT[:, 0].tolist() + LAT[:, -1].tolist())
    # Snap the metric grid to whole cells so the same call always gives the same grid.
    x0, x1 = math.ceil(min(ex) / cell_size) * cell_size, math.floor(max(ex) / cell_size) * cell_size
    y0, y1 = math.ceil(min(ey) / cell_size) * cell_size, math.floor(max(ey) / cell_size) * cell_size
    xs = np.arange(x0, x1 + 0.5 * cell_size, cell_size)
    ys = np.arange(y0, y1 + 0.5 * cell_size, cell_size)
    X, Y = np.meshgrid(xs, ys)
    qlon, qlat = inv.transform(X, Y)
    interp = RegularGridInterpolator((lat, lon), elev, bounds_error=False, fill_value=np.nan)
    out = interp(np.column_stack([np.ravel(qlat), np.ravel(qlon)])).reshape(X.shape)
    valid = np.isfinite(out)
    return Terrain(np.where(valid, out, 0.0), valid, float(cell_size), (float(x0), float(y0)),
                   CRS.from_epsg(epsg).to_wkt(), None)
