"""Terrain maps: loading rasters and point clouds, obstacles, synthetic terrains, queries."""

from ompl_terrain.terrain.loaders import load_terrain
from ompl_terrain.terrain.map import TerrainMap

__all__ = ["TerrainMap", "load_terrain"]
