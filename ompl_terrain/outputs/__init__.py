"""What a run leaves behind: :mod:`~ompl_terrain.outputs.files` (CSV, JSON, ROS path),
:mod:`~ompl_terrain.outputs.gis` (GeoJSON, GeoPackage), :mod:`~ompl_terrain.outputs.plot` (maps
and paths drawn on them: hillshade, obstacles, surfaces, speed-coloured paths),
:mod:`~ompl_terrain.outputs.figures` (the path and profile figures of results) and
:mod:`~ompl_terrain.outputs.folder` (output folders, staged and committed whole)."""
