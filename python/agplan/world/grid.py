"""The world a plan lives in: elevation grid, drivable mask, no-fly polygons.

Every lookup follows docs/discretisation.md exactly (bilinear between cell centres with
the doc's clamping, EDT with the outside of the map non-drivable, SDF of the no-fly
cells), because the C++ core, the NumPy reference and the verifier must agree on them
number for number.
"""
from __future__ import annotations

import json
import math
from functools import cached_property
from pathlib import Path
from typing import Iterable, List, Sequence, Tuple

import numpy as np

__all__ = ["World", "circle", "points_in_polygon", "NO_ZONE_SDF", "WORLD_KEYS", "MAX_CELLS",
           "check_cells"]

# SDF value everywhere when the world has no no-fly zone (discretisation.md).
NO_ZONE_SDF = 1e6


def circle(cx: float, cy: float, r: float, n: int = 32) -> np.ndarray:
    """A circle of radius r as an n-gon (k, 2), vertices on the circle, counter-clockwise."""
    if not (math.isfinite(r) and r > 0):
        raise ValueError(f"circle radius must be finite and > 0, got {r!r}")
    if n < 3:
        raise ValueError(f"circle needs n >= 3 vertices, got {n!r}")
    t = np.arange(n) * (2.0 * math.pi / n)
    return np.column_stack([cx + r * np.cos(t), cy + r * np.sin(t)])


def points_in_polygon(x, y, poly) -> np.ndarray:
    """Even-odd rule: is each point (x, y) inside the closed polygon (k, 2)?

    A horizontal ray to +x is cast from each point and the edges it crosses are counted;
    the loop runs over edges so memory stays O(points) for large grids.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    p = np.asarray(poly, dtype=float)
    inside = np.zeros(np.broadcast(x, y).shape, dtype=bool)
    xj, yj = p[-1]
    for xi, yi in p:
        # The half-open test (yi > y) != (yj > y) counts a vertex on the ray once.
        straddle = (yi > y) != (yj > y)
        if np.any(straddle):
            with np.errstate(divide="ignore", invalid="ignore"):
                xc = xi + (y - yi) * (xj - xi) / (yj - yi)
            inside ^= straddle & (x < xc)
        xj, yj = xi, yi
    return inside


# Grids larger than this are refused up front, naming the memory they would need: the
# peak memory of a plan per cell of its world (the grids in double and float, the distance
# transforms' work arrays, the road graph) is 77 bytes at 4000 x 4000 cells, measured by
# benchmarks/large_world.py (docs/results.md), so this cap is about 1.9 GiB.
MAX_CELLS = 25_000_000
BYTES_PER_CELL = 80


def check_cells(shape, what: str) -> None:
    cells = int(np.prod(shape, dtype=np.float64)) if len(shape) else 1
    if cells > MAX_CELLS:
        raise ValueError(f"{what} has {' x '.join(map(str, shape))} cells, more than agplan "
                         f"handles ({MAX_CELLS:,} cells); planning on it would need about "
                         f"{cells * BYTES_PER_CELL / 2 ** 30:.1f} GiB ({BYTES_PER_CELL} bytes a "
                         f"cell); use a coarser cell size or a smaller area")


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


class World:
    """Elevation grid (metres), drivable mask, cell size, origin and no-fly polygons.

    `origin` is the centre of cell [0, 0]; x runs along columns, y along rows. The arrays
    are stored read-only so that the cached EDT and SDF grids can never go stale.
    `crs` is the WKT of a georeferenced world's coordinates (None: a local metric grid).
    """
    crs = None

    def __init__(self, elevation, drivable, cell_size: float, origin=(0.0, 0.0),
                 nofly: Iterable[Sequence[Sequence[float]]] = ()):
        try:
            shape = np.shape(elevation)
        except ValueError as e:   # ragged nested lists
            raise ValueError(f"elevation must be a 2-D grid of numbers ({e})") from None
        check_cells(shape, "elevation")
        try:
            elev = np.array(elevation, dtype=float)
        except (TypeError, ValueError) as e:
            raise ValueError(f"elevation must be a 2-D grid of numbers ({e})") from None
        if elev.ndim != 2:
            raise ValueError(f"elevation must be a 2-D grid, got shape {elev.shape}")
        if elev.shape[0] < 2 or elev.shape[1] < 2:
            raise ValueError(f"elevation must have at least 2 x 2 cells (bilinear lookup), "
                             f"got shape {elev.shape}")
        if not np.all(np.isfinite(elev)):
            r, c = np.argwhere(~np.isfinite(elev))[0]
            raise ValueError(f"elevation must be finite, got {float(elev[r, c])!r} at cell [{r}, {c}]")

        drv = np.asarray(drivable)
        if drv.shape != elev.shape:
            raise ValueError(f"drivable must have the shape of elevation {elev.shape}, "
                             f"got {drv.shape}")
        if drv.dtype != bool:
            if not np.issubdtype(drv.dtype, np.number) or not np.all(np.isin(drv, (0, 1))):
                raise ValueError(f"drivable must be boolean (or 0/1), got dtype {drv.dtype}")
        drv = np.array(drv, dtype=bool)

        try:
            cs = float(cell_size)
        except (TypeError, ValueError):
            raise ValueError(f"cell_size must be a number, got {cell_size!r}") from None
        if not (math.isfinite(cs) and cs > 0):
            raise ValueError(f"cell_size must be finite and > 0, got {cell_size!r}")

        org = np.array(origin, dtype=float).ravel()
        if org.shape != (2,) or not np.all(np.isfinite(org)):
            raise ValueError(f"origin must be two finite numbers (x, y), got {origin!r}")

        polys: List[np.ndarray] = []
        for j, p in enumerate(nofly if nofly is not None else ()):
            try:
                a = np.array(p, dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"nofly[{j}] must be a list of [x, y] vertices, got {p!r}") from None
            if a.ndim != 2 or a.shape[1] != 2:
                raise ValueError(f"nofly[{j}] must have shape (k, 2), got {a.shape}")
            if len(a) < 3:
                raise ValueError(f"nofly[{j}] must have >= 3 vertices, got {len(a)}")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"nofly[{j}] vertices must be finite, got {a.tolist()!r}")
            polys.append(_readonly(a))

        self.elevation = _readonly(elev)
        self.drivable = _readonly(drv)
        self.cell_size = cs
        self.origin = (float(org[0]), float(org[1]))
        self.nofly = polys

    def __repr__(self) -> str:
        xmin, xmax, ymin, ymax = self.bounds
        return (f"World({self.shape[0]} x {self.shape[1]} cells of {self.cell_size:g} m, "
                f"x [{xmin:g}, {xmax:g}], y [{ymin:g}, {ymax:g}], "
                f"{int(self.drivable.sum())} drivable cells, {len(self.nofly)} no-fly zones)")

    # ------------------------------------------------------------------ geometry
    @property
    def shape(self) -> Tuple[int, int]:
        return self.elevation.shape

    @property
    def bounds(self) -> Tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) of the cell centres."""
        rows, cols = self.shape
        ox, oy = self.origin
        return (ox, ox + (cols - 1) * self.cell_size, oy, oy + (rows - 1) * self.cell_size)

    def contains(self, x, y) -> np.ndarray:
        """True where (x, y) lies within the cell-centre bounds (where lookups are exact,
        not clamped)."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        xmin, xmax, ymin, ymax = self.bounds
        return (x >= xmin) & (x <= xmax) & (y >= ymin) & (y <= ymax)

    def cell_centres(self) -> Tuple[np.ndarray, np.ndarray]:
        """(X, Y) grids of cell-centre coordinates, shape of the world."""
        rows, cols = self.shape
        ox, oy = self.origin
        xs = ox + np.arange(cols) * self.cell_size
        ys = oy + np.arange(rows) * self.cell_size
        return np.meshgrid(xs, ys)

    def bilinear(self, grid, x, y) -> np.ndarray:
        """Bilinear lookup of `grid` (the world's shape) at (x, y), as in
        docs/discretisation.md (coordinates clamped to the cell-centre range)."""
        g = np.asarray(grid, dtype=float)
        rows, cols = self.shape
        if g.shape != (rows, cols):
            raise ValueError(f"grid must have the world's shape {self.shape}, got {g.shape}")
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        fc = np.clip((x - self.origin[0]) / self.cell_size, 0.0, cols - 1)
        fr = np.clip((y - self.origin[1]) / self.cell_size, 0.0, rows - 1)
        c0 = np.minimum(np.floor(fc), cols - 2).astype(np.intp)
        r0 = np.minimum(np.floor(fr), rows - 2).astype(np.intp)
        tx = fc - c0
        ty = fr - r0
        return ((1 - ty) * ((1 - tx) * g[r0, c0] + tx * g[r0, c0 + 1])
                + ty * ((1 - tx) * g[r0 + 1, c0] + tx * g[r0 + 1, c0 + 1]))

    def height(self, x, y) -> np.ndarray:
        """Terrain elevation H(x, y), metres."""
        return self.bilinear(self.elevation, x, y)

    # ------------------------------------------------------------------ UGV clearance
    @cached_property
    def edt_grid(self) -> np.ndarray:
        """Distance (m) from each cell centre to the nearest non-drivable cell centre,
        the outside of the map counting as non-drivable."""
        # One ring of non-drivable cells stands for everything outside the map.
        padded = np.pad(self.drivable, 1, mode="constant", constant_values=False)
        from scipy import ndimage  # lazily: SciPy's import costs a command's start-up
        d = ndimage.distance_transform_edt(padded)[1:-1, 1:-1] * self.cell_size
        return _readonly(np.ascontiguousarray(d, dtype=float))

    def clearance(self, x, y) -> np.ndarray:
        """EDT(x, y): bilinear lookup of edt_grid, metres."""
        return self.bilinear(self.edt_grid, x, y)

    # ------------------------------------------------------------------ no-fly zones
    @cached_property
    def nofly_mask(self) -> np.ndarray:
        """Cells whose centre lies inside a no-fly polygon (even-odd rule per polygon,
        union over polygons)."""
        rows, cols = self.shape
        mask = np.zeros((rows, cols), dtype=bool)
        ox, oy = self.origin
        cs = self.cell_size
        for p in self.nofly:
            # Only the polygon's bounding box of cells can be inside it.
            c_lo = max(0, int(math.floor((p[:, 0].min() - ox) / cs)))
            c_hi = min(cols - 1, int(math.ceil((p[:, 0].max() - ox) / cs)))
            r_lo = max(0, int(math.floor((p[:, 1].min() - oy) / cs)))
            r_hi = min(rows - 1, int(math.ceil((p[:, 1].max() - oy) / cs)))
            if c_lo > c_hi or r_lo > r_hi:
                continue
            xs = ox + np.arange(c_lo, c_hi + 1) * cs
            ys = oy + np.arange(r_lo, r_hi + 1) * cs
            X, Y = np.meshgrid(xs, ys)
            mask[r_lo:r_hi + 1, c_lo:c_hi + 1] |= points_in_polygon(X, Y, p)
        return _readonly(mask)

    @cached_property
    def sdf_grid(self) -> np.ndarray:
        """Signed distance (m) of each cell centre to the no-fly cells: + distance to the
        nearest inside centre for an outside centre, - distance to the nearest outside
        centre for an inside one. +1e6 everywhere without zones."""
        inside = self.nofly_mask
        if not inside.any():
            # No zone (or zones too small to hold a cell centre): nothing to keep away from.
            return _readonly(np.full(self.shape, NO_ZONE_SDF))
        if inside.all():
            return _readonly(np.full(self.shape, -NO_ZONE_SDF))
        cs = self.cell_size
        from scipy import ndimage
        d_out = ndimage.distance_transform_edt(~inside) * cs   # outside: to nearest inside
        d_in = ndimage.distance_transform_edt(inside) * cs     # inside: to nearest outside
        return _readonly(np.where(inside, -d_in, d_out).astype(float))

    def nofly_sdf(self, x, y) -> np.ndarray:
        """SDF(x, y): bilinear lookup of sdf_grid (what the optimiser uses)."""
        return self.bilinear(self.sdf_grid, x, y)

    def in_nofly(self, x, y) -> np.ndarray:
        """True where (x, y) is inside any no-fly polygon (exact, even-odd rule)."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        out = np.zeros(np.broadcast(x, y).shape, dtype=bool)
        for p in self.nofly:
            out |= points_in_polygon(x, y, p)
        return out

    # ------------------------------------------------------------------ files
    def save(self, path) -> None:
        """Write an .npz with the keys elevation, drivable, cell_size, origin, nofly_json
        (and crs_wkt when the world has a CRS)."""
        with open(path, "wb") as f:   # a file object keeps numpy from appending ".npz"
            self.save_to(f)

    def save_to(self, f) -> None:
        """save() into an open binary file."""
        nofly_json = json.dumps([p.tolist() for p in self.nofly])
        # A georeferenced world also keeps its CRS (WKT), which exports need for WGS84.
        extra = {"crs_wkt": np.array(self.crs)} if getattr(self, "crs", None) else {}
        np.savez(f, elevation=self.elevation, drivable=self.drivable,
                 cell_size=np.float64(self.cell_size),
                 origin=np.array(self.origin, dtype=float),
                 nofly_json=np.array(nofly_json), **extra)

    @classmethod
    def load(cls, path) -> "World":
        """Read a world written by save(). Raises FileNotFoundError when there is no such
        file and ValueError, naming the file, when it is not a valid world .npz."""
        path = Path(path)
        if not path.exists():
            raise FileNotFoundError(f"{path}: no such file")
        if path.is_dir():
            raise ValueError(f"{path}: is a folder, not a world .npz file")
        # numpy's readers raise whatever their parsers do on damaged bytes (ValueError,
        # EOFError, zlib.error, tokenize.TokenError, ...): every one of them means the same
        # thing here, a file that is not a readable world.
        # Our own handle: numpy leaves its own open when a damaged file fails half way.
        with open(path, "rb") as fh:
            try:
                z = np.load(fh, allow_pickle=False)
            except MemoryError:
                raise
            except Exception as e:  # noqa: BLE001
                raise ValueError(f"{path}: not a world .npz file (numpy cannot read it: "
                                 f"{type(e).__name__})") from None
            if not isinstance(z, np.lib.npyio.NpzFile):
                raise ValueError(f"{path}: a single .npy array, not a world .npz file")
            with z:
                missing = set(WORLD_KEYS) - set(z.files)
                if missing:
                    raise ValueError(f"{path}: missing keys {sorted(missing)} in the world file "
                                     f"(a world .npz has {', '.join(WORLD_KEYS)})")
                try:
                    shapes = {key: _npz_shape(z, key) for key in ("elevation", "drivable")}
                except MemoryError:
                    raise
                except Exception as e:  # noqa: BLE001
                    raise ValueError(f"{path}: the world file is damaged ({type(e).__name__})") from None
                for key, shape in shapes.items():   # before reading them into memory
                    check_cells(shape, f"{path}: {key}")
                try:
                    arrays = {k: z[k] for k in WORLD_KEYS}
                    crs = z["crs_wkt"] if "crs_wkt" in z.files else None
                except MemoryError:
                    raise
                except Exception as e:  # noqa: BLE001
                    raise ValueError(f"{path}: the world file is damaged ({type(e).__name__})") from None
        try:
            world = cls(*_world_args(path, arrays))
        except ValueError as e:
            raise ValueError(f"{path}: {e}" if not str(e).startswith(str(path)) else str(e)) from None
        if crs is not None and (crs.dtype.kind != "U" or crs.size != 1):
            raise ValueError(f"{path}: crs_wkt must be one string, got dtype {crs.dtype}")
        world.crs = None if crs is None else str(crs.reshape(()))
        world.source = {"kind": "npz", "path": str(path.resolve())}
        return world


# The keys of a world .npz (a contract for other tools).
WORLD_KEYS = ("elevation", "drivable", "cell_size", "origin", "nofly_json")


def _npz_shape(z, key: str) -> tuple:
    """The shape of array `key` of an open .npz, from its header alone."""
    with z.zip.open(f"{key}.npy") as f:
        version = np.lib.format.read_magic(f)
        if version == (1, 0):
            shape, _, _ = np.lib.format.read_array_header_1_0(f)
        else:
            shape, _, _ = np.lib.format.read_array_header_2_0(f)
    return tuple(shape)


def _world_args(path, a: dict):
    """World() arguments from the arrays of a world file, ValueError naming the key."""
    def scalar(key):
        v = a[key]
        if v.dtype.kind not in "iuf" or v.size != 1:
            raise ValueError(f"{path}: {key} must be one number, got an array of shape "
                             f"{v.shape} and dtype {v.dtype}")
        return float(v.reshape(()))
    cell_size = scalar("cell_size")
    origin = a["origin"]
    if origin.dtype.kind not in "iuf" or origin.shape != (2,):
        raise ValueError(f"{path}: origin must be two numbers, got shape {origin.shape} "
                         f"and dtype {origin.dtype}")
    text = a["nofly_json"]
    if text.dtype.kind != "U" or text.size != 1:
        raise ValueError(f"{path}: nofly_json must be one string, got dtype {text.dtype}")
    try:
        nofly = json.loads(str(text.reshape(())))
    except ValueError as e:
        raise ValueError(f"{path}: nofly_json is not valid JSON ({e})") from None
    if not isinstance(nofly, list):
        raise ValueError(f"{path}: nofly_json must be a list of polygons, got {type(nofly).__name__}")
    for key in ("elevation", "drivable"):
        if a[key].dtype.kind not in "biuf":
            raise ValueError(f"{path}: {key} must be numbers, got dtype {a[key].dtype}")
    return a["elevation"], a["drivable"], cell_size, tuple(origin.tolist()), nofly
