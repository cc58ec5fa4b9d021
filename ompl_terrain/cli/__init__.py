"""The ``ompl-terrain`` command, one module per command, as rasterio's CLI is:
:mod:`~ompl_terrain.cli.main` (the parser and ``main``, the console script), ``plan``,
``compare``, ``info`` (``scenarios``, ``planners``), ``terrain``, ``compile`` and ``bench``
(``bench``, ``report``); beside them the options they share (``options``, ``guards``),
``exit_codes``, ``console`` (progress on a terminal) and ``plan_files`` (the files ``plan``
writes)."""
