"""The world a plan lives in: the elevation grid with its drivable mask and no-fly zones,
the built-in paper-like world, and road paths over the grid."""
from .grid import NO_ZONE_SDF, World, circle, points_in_polygon
from .roads import path_heading, resample, road_heading, road_path
from .worldgen import paper_world

__all__ = ["World", "circle", "points_in_polygon", "NO_ZONE_SDF", "paper_world",
           "road_path", "road_heading", "path_heading", "resample"]
