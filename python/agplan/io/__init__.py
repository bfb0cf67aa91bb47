"""Files from and for other tools: terrain and no-fly readers, trajectory exports."""
from .terrain import DEFAULT_MAX_SLOPE_DEG, Terrain, read_dem, read_terrain, terrain_world, to_utm

__all__ = ["read_dem", "read_terrain", "terrain_world", "to_utm", "Terrain",
           "DEFAULT_MAX_SLOPE_DEG"]
