"""One planning run: :mod:`~ompl_terrain.run.plan` (the ``plan()`` driver: run a planner,
re-simulate, build the trajectory), :mod:`~ompl_terrain.run.resimulate` (the re-simulation
every reported path goes through), :mod:`~ompl_terrain.run.result` (``PlanResult``),
:mod:`~ompl_terrain.run.progress` (progress reports while a planner runs) and
:mod:`~ompl_terrain.run.precompile` (compiling every kernel ahead of the first run)."""
