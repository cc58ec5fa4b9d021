"""ompl_terrain: near time-optimal kinodynamic planning over LiDAR terrain, as an OMPL plugin."""

__version__ = "0.1.0"
