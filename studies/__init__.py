"""Studies behind the docs (not installed): calibration searches, robustness checks, diagnostics.

Run from the repository root as modules, e.g. ``python -m studies.plant_calibration --help``.
"""
