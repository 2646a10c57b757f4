"""Inputs only: the validated schema, dimensional input, speed profiles and units.

Nothing here imports numba, xarray or the solvers, so loading and checking a
config stays cheap (the CLI's ``--help`` and error paths rely on that).
"""
