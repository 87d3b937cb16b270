"""Gait-cycle tools: loaders, events, normalisation, periodic smoothing, hip-robot references.

- :mod:`.io` — OpenSim ``.mot``/``.sto`` and CSV loaders (clear BadInput for malformed files);
- :mod:`.events` — heel strike / toe-off from vertical GRF, 0–100 % cycle normalisation;
- :mod:`.spline` — periodic C2 least-squares cubic splines (seed 004 §3.3) with analytic
  velocity and acceleration;
- :mod:`.reference` — a gait cycle (thigh, vertical hip, knee, GRF) from files or built in.
"""

from .events import GaitEvents, detect_events, first_cycle, normalise, percent_grid
from .io import Table, load_csv, load_opensim, load_table
from .reference import GaitCycle, builtin_cycle, load_cycle, shank_force
from .spline import PeriodicSpline, fit_periodic

__all__ = ["GaitCycle", "GaitEvents", "PeriodicSpline", "Table", "builtin_cycle", "detect_events", "first_cycle",
           "fit_periodic", "load_csv", "load_cycle", "load_opensim", "load_table", "normalise", "percent_grid",
           "shank_force"]
