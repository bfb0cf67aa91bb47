"""Terrain readers: files made by the real tools (rasterio writes the GeoTIFF, the .asc is
written by hand in both corner conventions) come back with exact elevations and cell
coordinates; slope drivability, nodata policy and CRS checks."""
import json
import math

import numpy as np
import pytest

from agplan.io.terrain import read_asc, read_dem, read_terrain, slope_deg, terrain_world, to_utm
from agplan.world import World

rasterio = pytest.importorskip("rasterio")
from affine import Affine  # noqa: E402


def from_origin(west, north, xsize, ysize):
    # rasterio's own from_origin multiplies Affines with `*`, which the affine release
    # installed beside it deprecates (a warning, so an error here).
    return Affine(xsize, 0.0, west, 0.0, -ysize, north)

UTM33 = "EPSG:32633"


def _grid(rng, rows=7, cols=9):
    # Values with many significant digits, so any interpolation or shift would show.
    return np.round(rng.uniform(100.0, 400.0, (rows, cols)), 3)


def _write_asc(path, north_first, x, y, cs, centre, nodata=None):
    key = "center" if centre else "corner"
    rows, cols = north_first.shape
    lines = [f"ncols {cols}", f"nrows {rows}", f"xll{key} {x!r}", f"yll{key} {y!r}",
             f"cellsize {cs!r}"]
    if nodata is not None:
        lines.append(f"NODATA_value {nodata}")
    lines += [" ".join(repr(float(v)) for v in row) for row in north_first]
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize("centre", [False, True])
def test_asc_round_trip_keeps_values_and_coordinates(tmp_path, rng, centre):
    north_first = _grid(rng)
    cs, x_ll, y_ll = 10.0, 500000.0, 4100000.0
    _write_asc(tmp_path / "d.asc", north_first, x_ll, y_ll, cs, centre)
    t = read_asc(tmp_path / "d.asc")
    np.testing.assert_array_equal(t.elevation, north_first[::-1])
    half = 0 if centre else cs / 2
    assert t.origin == (x_ll + half, y_ll + half)
    assert t.cell_size == cs and t.valid.all()
    # The north-western value in the file sits at the top-left cell centre.
    w = terrain_world(t)
    rows, cols = north_first.shape
    assert w.height(t.origin[0], t.origin[1] + (rows - 1) * cs) == north_first[0, 0]
    assert w.height(t.origin[0] + (cols - 1) * cs, t.origin[1]) == north_first[-1, -1]


def test_geotiff_written_by_rasterio_round_trips(tmp_path, rng):
    north_first = _grid(rng)
    cs, west, north = 10.0, 500000.0, 4100090.0
    path = tmp_path / "d.tif"
    with rasterio.open(path, "w", driver="GTiff", height=north_first.shape[0],
                       width=north_first.shape[1], count=1, dtype="float64", crs=UTM33,
                       transform=from_origin(west, north, cs, cs)) as dst:
        dst.write(north_first, 1)
    t = read_terrain(path)
    np.testing.assert_array_equal(t.elevation, north_first[::-1])
    rows = north_first.shape[0]
    assert t.origin == (west + cs / 2, north - (rows - 0.5) * cs)
    # The same grid as an .asc gives the same world, cell for cell.
    _write_asc(tmp_path / "d.asc", north_first, west, north - rows * cs, cs, centre=False)
    a = read_asc(tmp_path / "d.asc")
    assert a.origin == t.origin
    w = read_dem(path)
    assert w.crs is not None and w.source["kind"] == "dem"
    # `agplan world --save` keys: the saved world reads back identical, CRS included.
    w.save(tmp_path / "w.npz")
    back = read_dem(tmp_path / "w.npz")
    np.testing.assert_array_equal(back.elevation, w.elevation)
    np.testing.assert_array_equal(back.drivable, w.drivable)
    assert back.origin == w.origin and back.crs == w.crs


def test_geographic_crs_is_refused_with_how_to_reproject(tmp_path, rng):
    path = tmp_path / "geo.tif"
    with rasterio.open(path, "w", driver="GTiff", height=5, width=5, count=1, dtype="float64",
                       crs="EPSG:4326", transform=from_origin(-84.4, 36.7, 1e-3, 1e-3)) as dst:
        dst.write(_grid(rng, 5, 5), 1)
    with pytest.raises(ValueError, match=r"geographic.*gdalwarp -t_srs"):
        read_dem(path)


def test_non_square_cells_are_refused(tmp_path, rng):
    path = tmp_path / "rect.tif"
    with rasterio.open(path, "w", driver="GTiff", height=5, width=5, count=1, dtype="float64",
                       crs=UTM33, transform=from_origin(0, 50, 10, 12)) as dst:
        dst.write(_grid(rng, 5, 5), 1)
    with pytest.raises(ValueError, match="square"):
        read_dem(path)


def test_nodata_policy(tmp_path, rng):
    north_first = np.full((6, 8), 50.0)
    north_first[1, 2] = -9999.0
    _write_asc(tmp_path / "n.asc", north_first, 0.0, 0.0, 5.0, centre=True, nodata=-9999)
    with pytest.raises(ValueError, match=r"nodata at row 1 \(from the north\), column 2"):
        read_dem(tmp_path / "n.asc", nodata="error")
    w = read_dem(tmp_path / "n.asc")   # default: an obstacle
    r = 6 - 1 - 1
    assert not w.drivable[r, 2] and w.elevation[r, 2] == 50.0
    # Its neighbours were sloped against the filled value: not drivable either.
    assert not w.drivable[r - 1:r + 2, 1:4].any()
    assert w.drivable.sum() == 6 * 8 - 9
    with pytest.raises(ValueError, match="nodata must be one of"):
        read_dem(tmp_path / "n.asc", nodata="zero")


def test_slope_threshold_and_road_mask(rng):
    from agplan.io.terrain import Terrain
    cs = 10.0
    x = np.arange(20) * cs
    # West half flat, east half a 30 % ramp (16.7 degrees).
    elev = np.tile(np.where(x < 100, 0.0, 0.3 * (x - 100)), (6, 1))
    t = Terrain(elev, np.ones_like(elev, bool), cs, (0.0, 0.0))
    assert np.allclose(slope_deg(elev, cs)[:, 12:], np.degrees(np.arctan(0.3)))
    w = terrain_world(t)
    assert w.drivable[:, :10].all() and not w.drivable[:, 11:].any()
    assert terrain_world(t, max_slope_deg=20).drivable.all()
    road = np.zeros_like(elev, bool)
    road[2:4] = True
    w2 = terrain_world(t, max_slope_deg=20, road_mask=road)
    np.testing.assert_array_equal(w2.drivable, road)
    for bad in (90, 0, -5, math.nan, "steep", True, None):
        with pytest.raises(ValueError) as e:
            terrain_world(t, max_slope_deg=bad)
        assert str(e.value) == f"max_slope_deg must be a number in (0, 90), got {bad!r}"
    with pytest.raises(ValueError, match="road_mask must have the DEM's shape"):
        terrain_world(t, road_mask=road[:3])


def test_road_mask_raster_file(tmp_path, rng):
    flat = np.zeros((6, 8))
    road = np.zeros((6, 8))
    road[2] = 1
    _write_asc(tmp_path / "d.asc", flat, 0.0, 0.0, 5.0, centre=True)
    _write_asc(tmp_path / "r.asc", road, 0.0, 0.0, 5.0, centre=True)
    w = read_dem(tmp_path / "d.asc", road_mask=tmp_path / "r.asc")
    np.testing.assert_array_equal(w.drivable, road[::-1].astype(bool))
    _write_asc(tmp_path / "off.asc", road, 5.0, 0.0, 5.0, centre=True)
    with pytest.raises(ValueError, match="DEM's grid"):
        read_dem(tmp_path / "d.asc", road_mask=tmp_path / "off.asc")


@pytest.mark.parametrize("text, match", [
    ("ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2 3\n4 5\n", "expected nrows x ncols"),
    ("ncols 3\nnrows 2\nxllcorner 0\nxllcenter 0\nyllcorner 0\ncellsize 1\n1 2 3\n4 5 6\n", "exactly one of xllcorner"),
    ("ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\n1 2 3\n4 5 6\n", "lacks cellsize"),
    ("ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize -1\n1 2 3\n4 5 6\n", "cellsize must be"),
    ("ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2 x\n4 5 6\n", "must be numbers"),
])
def test_bad_asc_names_the_field(tmp_path, text, match):
    (tmp_path / "b.asc").write_text(text)
    with pytest.raises(ValueError, match=match):
        read_asc(tmp_path / "b.asc")


def test_missing_file_is_bad_input(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        read_dem(tmp_path / "none.tif")


def test_to_utm_keeps_a_plane_plane(rng):
    pytest.importorskip("pyproj")
    from pyproj import Transformer
    lon = np.linspace(-84.5, -84.45, 40)
    lat = np.linspace(36.65, 36.6, 50)   # north first, as the file stores it
    # A plane in UTM metres sampled at the geographic nodes must resample to the same plane.
    fwd = Transformer.from_crs("EPSG:4326", "EPSG:32616", always_xy=True)
    X, Y = fwd.transform(*np.meshgrid(lon, lat))
    elev = 0.01 * (X - X.min()) + 0.02 * (Y - Y.min())
    t = to_utm(elev, lon, lat, 25.0)
    assert "32616" in t.crs or "UTM zone 16N" in t.crs
    assert t.valid.mean() > 0.8
    xs = t.origin[0] + np.arange(t.elevation.shape[1]) * 25.0
    ys = t.origin[1] + np.arange(t.elevation.shape[0]) * 25.0
    XX, YY = np.meshgrid(xs, ys)
    want = 0.01 * (XX - X.min()) + 0.02 * (YY - Y.min())
    assert np.max(np.abs(t.elevation - want)[t.valid]) < 0.05
    w = terrain_world(t)
    assert not w.drivable[~t.valid].any()


def test_a_result_on_a_dem_finds_its_world_again(tmp_path, rng):
    from agplan.report.results import load_world_for
    north_first = _grid(rng)
    _write_asc(tmp_path / "d.asc", north_first, 0.0, 0.0, 10.0, centre=False)
    w = read_dem(tmp_path / "d.asc", max_slope_deg=40.0)
    again = load_world_for({"world": w.source})
    np.testing.assert_array_equal(again.drivable, w.drivable)
    np.testing.assert_array_equal(again.elevation, w.elevation)


def test_geotiff_nodata_is_masked(tmp_path, rng):
    north_first = _grid(rng)
    north_first[0, 3] = -32768.0
    path = tmp_path / "n.tif"
    with rasterio.open(path, "w", driver="GTiff", height=north_first.shape[0],
                       width=north_first.shape[1], count=1, dtype="float64", crs=UTM33,
                       nodata=-32768.0, transform=from_origin(0.0, 70.0, 10.0, 10.0)) as dst:
        dst.write(north_first, 1)
    t = read_terrain(path)
    assert (~t.valid).sum() == 1 and not t.valid[-1, 3]
    with pytest.raises(ValueError, match=r"row 0 \(from the north\), column 3"):
        read_dem(path, nodata="error")


def test_wgs84_geotiff_resampled_to_utm_on_request(tmp_path):
    pytest.importorskip("pyproj")
    from pyproj import Transformer
    rows, cols, deg = 40, 50, 1.0 / 1200
    west, north = -84.40, 36.70
    lon = west + (np.arange(cols) + 0.5) * deg
    lat = north - (np.arange(rows) + 0.5) * deg
    fwd = Transformer.from_crs("EPSG:4326", "EPSG:32616", always_xy=True)
    X, Y = fwd.transform(*np.meshgrid(lon, lat))
    plane = 300.0 + 0.05 * (X - X.min()) - 0.03 * (Y - Y.min())
    path = tmp_path / "geo.tif"
    with rasterio.open(path, "w", driver="GTiff", height=rows, width=cols, count=1,
                       dtype="float64", crs="EPSG:4326",
                       transform=from_origin(west, north, deg, deg)) as dst:
        dst.write(plane, 1)
    w = read_dem(path, utm_cell=20.0)
    assert "UTM zone 16N" in w.crs and w.cell_size == 20.0 and w.source["utm_cell"] == 20.0
    Xw, Yw = w.cell_centres()
    inside = w.drivable   # cells inside the source and off its edge
    want = 300.0 + 0.05 * (Xw - X.min()) - 0.03 * (Yw - Y.min())
    assert inside.mean() > 0.6
    assert np.max(np.abs(w.elevation - want)[inside]) < 0.05
    from agplan.report.results import load_world_for
    np.testing.assert_array_equal(load_world_for({"world": w.source}).elevation, w.elevation)


def test_road_lines_buffered_to_a_width(tmp_path):
    pytest.importorskip("shapely")
    flat = np.zeros((20, 30))
    _write_asc(tmp_path / "d.asc", flat, 0.0, 0.0, 2.0, centre=True)
    road = {"type": "Feature", "properties": {},
            "geometry": {"type": "LineString", "coordinates": [[0, 20], [58, 20]]}}
    (tmp_path / "r.geojson").write_text(json.dumps(road))
    w = read_dem(tmp_path / "d.asc", road_mask=tmp_path / "r.geojson", road_width_m=8.0)
    X, Y = w.cell_centres()
    np.testing.assert_array_equal(w.drivable, np.abs(Y - 20.0) <= 4.0)
    assert w.source["road_width_m"] == 8.0
    (tmp_path / "p.geojson").write_text(json.dumps(
        {"type": "Polygon", "coordinates": [[[0, 0], [1, 0], [1, 1], [0, 0]]]}))
    with pytest.raises(ValueError, match="no LineString"):
        read_dem(tmp_path / "d.asc", road_mask=tmp_path / "p.geojson")
