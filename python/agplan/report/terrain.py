"""The terrain as the figures and the page draw it, without matplotlib: the page of
`agplan plan` is written by a process that never imports it (the figures are drawn by
another), and matplotlib's import is a good part of a second."""
from __future__ import annotations

import math

import numpy as np

__all__ = ["downsample", "TERRAIN_RGB"]

# matplotlib's "terrain" colour map without its blue (sea) end, as report.plots.terrain_cmap
# makes it, at 0, 0.1, ..., 1 (0-255 per channel): the page's colour scale.
# tests/test_view.py checks these against terrain_cmap().
TERRAIN_RGB = ((1, 204, 102), (72, 218, 116), (153, 234, 132), (229, 249, 147),
               (230, 223, 139), (190, 171, 117), (152, 123, 97), (141, 109, 102),
               (179, 157, 153), (219, 208, 206), (255, 255, 255))


def downsample(world, target=150):
    """Every s-th cell centre and elevation (s so that the longer side has about `target`
    cells), and the road share of each face: of the s x s block starting at its
    lower-left vertex. Returns X, Y, Z and that share, each (ceil(rows/s), ceil(cols/s))."""
    rows, cols = world.shape
    s = max(1, int(math.ceil(max(rows, cols) / float(target))))
    X, Y = world.cell_centres()
    Xs, Ys, Zs = X[::s, ::s], Y[::s, ::s], np.asarray(world.elevation)[::s, ::s]
    from scipy import ndimage  # lazily: its import is start-up time
    frac = ndimage.uniform_filter(np.asarray(world.drivable, dtype=float), size=s,
                                  mode="nearest", origin=-(s // 2) if s > 1 else 0)
    return Xs, Ys, Zs, frac[::s, ::s]
