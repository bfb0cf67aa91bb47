"""GeoJSON no-fly zones: in the DEM's CRS as given, reprojected from WGS84 when the file
says so, holes dropped, non-areas skipped, bad files named."""
import json

import numpy as np
import pytest

pytest.importorskip("shapely")
pyproj = pytest.importorskip("pyproj")

from agplan.io.nofly import read_nofly, with_nofly  # noqa: E402
from agplan.world import World  # noqa: E402

UTM16 = pyproj.CRS.from_epsg(32616).to_wkt()


def _fc(*geoms, crs=None):
    doc = {"type": "FeatureCollection",
           "features": [{"type": "Feature", "properties": {}, "geometry": g} for g in geoms]}
    if crs:
        doc["crs"] = {"type": "name", "properties": {"name": crs}}
    return doc


def test_polygons_in_dem_crs_are_taken_as_given(tmp_path):
    E, N = 736000.0, 4046000.0   # UTM coordinates, as a file in the DEM's CRS has them

    def at(ring):
        return [[E + x, N + y] for x, y in ring]
    square = at([[0, 0], [10, 0], [10, 10], [0, 10], [0, 0]])
    hole = at([[2, 2], [4, 2], [4, 4], [2, 2]])
    multi = [[at([[20, 0], [30, 0], [25, 8], [20, 0]])], [at([[40, 0], [50, 0], [45, 8], [40, 0]])]]
    doc = _fc({"type": "Polygon", "coordinates": [square, hole]},
              {"type": "MultiPolygon", "coordinates": multi},
              {"type": "LineString", "coordinates": at([[0, 0], [5, 5]])})
    (tmp_path / "z.geojson").write_text(json.dumps(doc))
    polys = read_nofly(tmp_path / "z.geojson", UTM16)
    assert len(polys) == 3
    np.testing.assert_array_equal(polys[0], np.array(square[:-1], float))
    # The hole is no way through: the world keeps out of the whole square.
    w = with_nofly(World(np.zeros((10, 10)), np.ones((10, 10), bool), 2.0, (E, N)), polys)
    assert w.in_nofly(E + 3, N + 3) and w.in_nofly(E + 45, N + 3) and not w.in_nofly(E + 35, N + 3)
    # Without a DEM CRS small numbers are local metres, taken as given too.
    (tmp_path / "l.geojson").write_text(json.dumps(_fc({"type": "Polygon", "coordinates": [
        [[0, 0], [10, 0], [10, 10], [0, 0]]]})))
    np.testing.assert_array_equal(read_nofly(tmp_path / "l.geojson", None)[0],
                                  [[0, 0], [10, 0], [10, 10]])


def test_wgs84_polygons_are_reprojected_into_the_dem_crs(tmp_path):
    fwd = pyproj.Transformer.from_crs("EPSG:4326", "EPSG:32616", always_xy=True)
    ring = [[-84.50, 36.60], [-84.49, 36.60], [-84.49, 36.61], [-84.50, 36.60]]
    doc = _fc({"type": "Polygon", "coordinates": [ring]}, crs="urn:ogc:def:crs:OGC:1.3:CRS84")
    (tmp_path / "z.geojson").write_text(json.dumps(doc))
    (poly,) = read_nofly(tmp_path / "z.geojson", UTM16)
    want = np.column_stack(fwd.transform([p[0] for p in ring[:-1]], [p[1] for p in ring[:-1]]))
    np.testing.assert_allclose(poly, want, rtol=0, atol=1e-6)
    # Without a DEM CRS there is nothing to reproject into.
    with pytest.raises(ValueError, match="no CRS to reproject"):
        read_nofly(tmp_path / "z.geojson", None)
    # RFC 7946 GeoJSON names no CRS: it is WGS84 by definition, and reprojected the same.
    del doc["crs"]
    (tmp_path / "rfc.geojson").write_text(json.dumps(doc))
    (again,) = read_nofly(tmp_path / "rfc.geojson", UTM16)
    np.testing.assert_array_equal(again, poly)


@pytest.mark.parametrize("text, match", [
    ("{", "not JSON"),
    ('{"features": []}', "not a GeoJSON object"),
    ('{"type": "Polygon", "coordinates": [[[0, 0], [1, "a"]]]}', "malformed Polygon"),
    ('{"type": "Polygon", "coordinates": [], "crs": {"type": "link"}}', "crs must be"),
])
def test_bad_geojson_names_the_problem(tmp_path, text, match):
    (tmp_path / "b.geojson").write_text(text)
    with pytest.raises(ValueError, match=match):
        read_nofly(tmp_path / "b.geojson", UTM16)
