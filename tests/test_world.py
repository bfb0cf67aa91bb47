"""World lookups against docs/discretisation.md and brute-force definitions."""
import json
import math

import numpy as np
import pytest

from agplan.world import NO_ZONE_SDF, World, circle, points_in_polygon


def ramp_world(rows=7, cols=9, cs=1.5, origin=(10.0, -4.0)):
    xs = origin[0] + np.arange(cols) * cs
    ys = origin[1] + np.arange(rows) * cs
    X, Y = np.meshgrid(xs, ys)
    return World(3.0 + 0.5 * X - 0.25 * Y, np.ones((rows, cols), bool), cs, origin)


def test_bilinear_is_exact_on_a_linear_ramp(rng):
    w = ramp_world()
    xmin, xmax, ymin, ymax = w.bounds
    assert (xmin, xmax, ymin, ymax) == (10.0, 22.0, -4.0, 5.0)
    x = rng.uniform(xmin, xmax, 500)
    y = rng.uniform(ymin, ymax, 500)
    np.testing.assert_allclose(w.height(x, y), 3.0 + 0.5 * x - 0.25 * y, atol=1e-12)
    # Cell centres, the last row/column included, give the grid values themselves.
    X, Y = w.cell_centres()
    np.testing.assert_allclose(w.height(X, Y), w.elevation, atol=1e-12)
    # Outside the cell-centre range the coordinates are clamped (discretisation.md).
    np.testing.assert_allclose(w.height(np.array([0.0, 100.0]), np.array([-50.0, 50.0])),
                               [3.0 + 0.5 * xmin - 0.25 * ymin, 3.0 + 0.5 * xmax - 0.25 * ymax])
    assert w.height(12.3, 1.1).shape == ()


def test_bilinear_follows_the_doc_formula(rng):
    g = rng.normal(size=(5, 6))
    w = World(g, np.ones(g.shape, bool), 2.0, (1.0, 3.0))
    for x, y in [(1.0, 3.0), (2.7, 4.1), (11.0, 11.0), (10.99, 5.0), (-7.0, 20.0)]:
        fc = min(max((x - 1.0) / 2.0, 0.0), 5.0)
        fr = min(max((y - 3.0) / 2.0, 0.0), 4.0)
        c0, r0 = min(math.floor(fc), 4), min(math.floor(fr), 3)
        tx, ty = fc - c0, fr - r0
        want = ((1 - ty) * ((1 - tx) * g[r0, c0] + tx * g[r0, c0 + 1])
                + ty * ((1 - tx) * g[r0 + 1, c0] + tx * g[r0 + 1, c0 + 1]))
        assert w.bilinear(g, x, y) == pytest.approx(want, abs=1e-14)


def test_contains_uses_the_cell_centre_bounds():
    w = ramp_world()
    got = w.contains(np.array([10.0, 22.0, 9.99, 22.01, 15.0]), np.array([-4.0, 5.0, 0.0, 0.0, 5.01]))
    assert got.tolist() == [True, True, False, False, False]


def test_edt_matches_brute_force_with_the_outside_non_drivable(rng):
    rows, cols, cs = 11, 13, 1.5
    mask = rng.random((rows, cols)) < 0.8
    w = World(np.zeros((rows, cols)), mask, cs)
    # Obstacles: non-drivable cells and the ring of cells just outside the map.
    obs = [(r, c) for r in range(-1, rows + 1) for c in range(-1, cols + 1)
           if not (0 <= r < rows and 0 <= c < cols) or not mask[r, c]]
    obs = np.array(obs, dtype=float)
    want = np.empty((rows, cols))
    for r in range(rows):
        for c in range(cols):
            want[r, c] = np.hypot(obs[:, 0] - r, obs[:, 1] - c).min() * cs
    np.testing.assert_allclose(w.edt_grid, want, atol=1e-12)
    assert np.all(w.edt_grid[~mask] == 0.0)
    X, Y = w.cell_centres()
    np.testing.assert_allclose(w.clearance(X, Y), want, atol=1e-12)
    assert w.edt_grid is w.edt_grid            # cached


def test_sdf_of_a_square_zone():
    rows, cols, cs = 20, 24, 1.0
    square = [(5.2, 4.2), (12.8, 4.2), (12.8, 11.8), (5.2, 11.8)]
    w = World(np.zeros((rows, cols)), np.ones((rows, cols), bool), cs, (0.0, 0.0), [square])
    X, Y = w.cell_centres()
    inside = (X > 5.2) & (X < 12.8) & (Y > 4.2) & (Y < 11.8)
    assert np.array_equal(w.nofly_mask, inside)
    sdf = w.sdf_grid
    assert np.all(sdf[inside] < 0) and np.all(sdf[~inside] > 0)
    # Brute force: distance to the nearest centre of the other kind.
    pin = np.column_stack([X[inside], Y[inside]])
    pout = np.column_stack([X[~inside], Y[~inside]])
    for (x, y), s in [((6.0, 5.0), -1.0), ((9.0, 8.0), -4.0), ((0.0, 0.0), None),
                      ((20.0, 8.0), 8.0), ((13.0, 12.0), math.sqrt(2))]:
        r, c = int(y), int(x)
        if sdf[r, c] < 0:
            want = -np.hypot(pout[:, 0] - x, pout[:, 1] - y).min()
        else:
            want = np.hypot(pin[:, 0] - x, pin[:, 1] - y).min()
        assert sdf[r, c] == pytest.approx(want)
        if s is not None:
            assert sdf[r, c] == pytest.approx(s)
    # Exact polygon test and the bilinear lookup.
    assert w.in_nofly(np.array([5.3, 5.1, 9.0, 12.9]), np.array([4.3, 8.0, 11.7, 8.0])).tolist() == \
        [True, False, True, False]
    assert w.nofly_sdf(9.0, 8.0) == pytest.approx(-4.0)
    assert w.nofly_sdf(20.0, 8.0) == pytest.approx(8.0)


def test_no_zone_sdf_is_large_everywhere():
    w = World(np.zeros((4, 5)), np.ones((4, 5), bool), 2.0)
    assert np.all(w.sdf_grid == NO_ZONE_SDF)
    assert not w.in_nofly(np.array([1.0, 3.0]), np.array([1.0, 2.0])).any()
    assert w.nofly_sdf(3.0, 3.0) == NO_ZONE_SDF


def test_even_odd_rule_on_a_concave_polygon():
    # A "U": the notch between its arms is outside.
    u = [(0, 0), (6, 0), (6, 6), (4, 6), (4, 2), (2, 2), (2, 6), (0, 6)]
    x = np.array([1.0, 3.0, 5.0, 3.0, 7.0, 3.0])
    y = np.array([5.0, 4.0, 5.0, 1.0, 1.0, -1.0])
    assert points_in_polygon(x, y, u).tolist() == [True, False, True, True, False, False]
    # A self-overlapping pentagram: its centre is covered twice, so it is outside.
    star = [(math.cos(a), math.sin(a)) for a in np.pi / 2 + np.arange(5) * 4 * np.pi / 5]
    assert not points_in_polygon(0.0, 0.0, star)
    assert points_in_polygon(0.0, 0.8, star)


def test_circle_helper():
    p = circle(3.0, -2.0, 5.0, n=20)
    assert p.shape == (20, 2)
    np.testing.assert_allclose(np.hypot(p[:, 0] - 3.0, p[:, 1] + 2.0), 5.0)
    with pytest.raises(ValueError, match="radius"):
        circle(0, 0, 0.0)
    with pytest.raises(ValueError, match="n >= 3"):
        circle(0, 0, 1.0, n=2)


def test_save_load_round_trip(tmp_path, rng):
    elev = rng.uniform(0, 50, (6, 8))
    drv = rng.random((6, 8)) < 0.5
    zones = [circle(5.0, 4.0, 3.0, 12), np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 3.0]])]
    w = World(elev, drv, 2.5, (-3.0, 7.0), zones)
    path = tmp_path / "w.npz"
    w.save(path)
    with np.load(path, allow_pickle=False) as z:
        assert sorted(z.files) == sorted(["elevation", "drivable", "cell_size", "origin", "nofly_json"])
        assert z["drivable"].dtype == bool
        polys = json.loads(str(z["nofly_json"]))
        assert len(polys) == 2 and polys[1] == [[0.0, 0.0], [4.0, 0.0], [0.0, 3.0]]
    v = World.load(path)
    np.testing.assert_array_equal(v.elevation, w.elevation)
    np.testing.assert_array_equal(v.drivable, w.drivable)
    assert v.cell_size == 2.5 and v.origin == (-3.0, 7.0)
    assert len(v.nofly) == 2
    for a, b in zip(v.nofly, w.nofly):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(v.edt_grid, w.edt_grid)
    np.testing.assert_array_equal(v.sdf_grid, w.sdf_grid)


def test_arrays_are_read_only():
    w = ramp_world()
    with pytest.raises(ValueError):
        w.elevation[0, 0] = 1.0
    with pytest.raises(ValueError):
        w.edt_grid[0, 0] = 1.0


@pytest.mark.parametrize("kwargs, field", [
    (dict(elevation=np.zeros(5)), "elevation"),
    (dict(elevation=np.zeros((1, 5)), drivable=np.ones((1, 5), bool)), "elevation"),
    (dict(elevation=np.where(np.eye(4, 5) > 0, np.nan, 0.0)), "elevation"),
    (dict(drivable=np.ones((5, 4), bool)), "drivable"),
    (dict(drivable=np.full((4, 5), 2)), "drivable"),
    (dict(cell_size=0.0), "cell_size"),
    (dict(cell_size=float("nan")), "cell_size"),
    (dict(cell_size=-1.0), "cell_size"),
    (dict(origin=(0.0,)), "origin"),
    (dict(origin=(0.0, float("inf"))), "origin"),
    (dict(nofly=[[(0, 0), (1, 0)]]), r"nofly\[0\]"),
    (dict(nofly=[circle(1, 1, 1), [(0, 0), (1, float("nan")), (1, 1)]]), r"nofly\[1\]"),
    (dict(nofly=[[0, 1, 2]]), r"nofly\[0\]"),
])
def test_validation_names_the_field(kwargs, field):
    args = dict(elevation=np.zeros((4, 5)), drivable=np.ones((4, 5), bool), cell_size=2.0,
                origin=(0.0, 0.0), nofly=[])
    args.update(kwargs)
    with pytest.raises(ValueError, match=field):
        World(**args)


def test_validation_reports_the_value():
    with pytest.raises(ValueError, match="-3"):
        World(np.zeros((3, 3)), np.ones((3, 3), bool), -3.0)
    with pytest.raises(ValueError, match="got 2"):
        World(np.zeros((3, 3)), np.ones((3, 3), bool), 1.0, nofly=[[(0, 0), (1, 1)]])


def test_paper_world_cache_gives_the_generated_world_and_survives_damage(tmp_path, monkeypatch):
    from agplan.world import worldgen
    monkeypatch.setenv("AGPLAN_CACHE_DIR", str(tmp_path))
    fresh = worldgen._generate(2.0)
    first = worldgen.paper_world()          # builds and stores
    files = list(tmp_path.glob("paper-world-*.npz"))
    assert len(files) == 1
    cached = worldgen.paper_world()         # reads the file
    for w in (first, cached):
        np.testing.assert_array_equal(w.elevation, fresh.elevation)
        np.testing.assert_array_equal(w.drivable, fresh.drivable)
        np.testing.assert_array_equal(w.edt_grid, fresh.edt_grid)
        np.testing.assert_array_equal(w.sdf_grid, fresh.sdf_grid)
        np.testing.assert_array_equal(w.nofly_mask, fresh.nofly_mask)
        assert not w.edt_grid.flags.writeable
        assert len(w.nofly) == len(fresh.nofly)
        for p, q in zip(w.nofly, fresh.nofly):
            np.testing.assert_array_equal(p, q)
        assert w.source == {"kind": "builtin", "name": "paper", "cell_size": 2.0}
    files[0].write_bytes(b"not an npz")     # a damaged cache is rebuilt, not an error
    again = worldgen.paper_world()
    np.testing.assert_array_equal(again.elevation, fresh.elevation)
    assert worldgen.World.load(files[0]).shape == fresh.shape


def test_paper_world_cache_can_be_switched_off(tmp_path, monkeypatch):
    from agplan.world import worldgen
    monkeypatch.setenv("AGPLAN_CACHE_DIR", "off")
    assert worldgen.cache_dir() is None
    monkeypatch.setenv("HOME", str(tmp_path))
    worldgen.paper_world()
    assert not list(tmp_path.rglob("*.npz"))


def _road_world(kind="builtin"):
    """A straight road 30 m wide across a 100 m x 60 m map of 2 m cells, of the `kind`
    a world's source names (the road path cache keeps the built-in worlds' paths)."""
    rows, cols = 30, 50
    drivable = np.zeros((rows, cols), dtype=bool)
    drivable[8:23, :] = True
    world = World(np.where(drivable, 0.0, 5.0), drivable, 2.0, (0.0, 0.0), [])
    world.source = {"kind": kind}
    return world


def test_a_road_path_is_found_once_and_kept_on_disk(tmp_path, monkeypatch):
    # The same path whether found now, remembered, or read back from the cache folder;
    # a damaged cache file is found again and replaced.
    from agplan.world import roads
    monkeypatch.setenv("AGPLAN_CACHE_DIR", str(tmp_path))
    roads._PATHS.clear()
    world = _road_world()
    fresh = roads._road_path(world, (14.0, 30.0), (84.0, 30.0))
    first = roads.road_path(world, (14.0, 30.0), (84.0, 30.0))
    np.testing.assert_array_equal(first, fresh)
    (stored,) = (tmp_path / "road-paths").glob("*.npy")
    first[:] = -1.0   # a caller's copy: what is remembered stays the path
    np.testing.assert_array_equal(roads.road_path(world, (14.0, 30.0), (84.0, 30.0)), fresh)
    roads._PATHS.clear()
    np.testing.assert_array_equal(roads.road_path(_road_world(), (14.0, 30.0), (84.0, 30.0)), fresh)
    # Other arguments, another path and file.
    roads.road_path(world, (14.0, 30.0), (60.0, 30.0))
    assert len(list((tmp_path / "road-paths").glob("*.npy"))) == 2
    stored.write_bytes(b"not a path")
    roads._PATHS.clear()
    np.testing.assert_array_equal(roads.road_path(world, (14.0, 30.0), (84.0, 30.0)), fresh)
    np.testing.assert_array_equal(np.load(stored), fresh)


def test_a_road_path_cache_can_be_switched_off(tmp_path, monkeypatch):
    from agplan.world import roads
    monkeypatch.setenv("AGPLAN_CACHE_DIR", "off")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    roads._PATHS.clear()
    roads.road_path(_road_world(), (14.0, 30.0), (84.0, 30.0))
    assert list(tmp_path.iterdir()) == []
    monkeypatch.setenv("AGPLAN_CACHE_DIR", str(tmp_path))   # and it is not for a DEM's
    roads.road_path(_road_world("user"), (14.0, 30.0), (84.0, 30.0))
    assert list(tmp_path.iterdir()) == []
