"""The unit constants of the boundary, one place (docs/architecture.md, "Units and signs").

Inside the package everything is SI; km/h, bar and g appear only where a number crosses the
boundary (configs, CLI, tables, the regulation's clauses). Multiply a value in the named unit by
the constant to get SI: ``50.0 * KMH`` [m/s], ``150.0 * BAR`` [Pa]; ``G`` [m/s^2] the standard
gravity of the vehicle model.
"""

from __future__ import annotations

G = 9.81  # [m/s^2] standard gravity used throughout the vehicle model
KMH = 1.0 / 3.6  # [m/s] per km/h
BAR = 1.0e5  # [Pa] per bar

__all__ = ["BAR", "G", "KMH"]
