"""The exit codes of ``ompl-terrain``, one set for every command."""

EXIT_OK = 0
EXIT_NO_PATH = 1
"""``plan``/``compare``: no path found (an answer, not an error)."""
EXIT_RUN_ERRORS = 1
"""``bench``: the campaign is complete, but some runs errored."""
EXIT_BAD_INPUT = 2
EXIT_INTERNAL = 3
EXIT_INTERRUPTED = 130
