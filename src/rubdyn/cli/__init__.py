"""The ``rubdyn`` command line: a thin typed layer over the Python API.

`app` holds the application and the simulate/modes/sweep/study/reproduce
commands, `hb` and `ramp` one command each, `common` the shared options.
"""

from rubdyn.cli.app import main  # noqa: F401  (the console-script entry point)
