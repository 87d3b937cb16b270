"""Optimisation campaigns: one ask/tell interface, three optimisers, two evaluation backends.

- :mod:`.space` — a bounded box of named parameters;
- :mod:`.pso` (neighbourhood PSO), :mod:`.bbo` (biogeography-based optimisation, seed 004 §4.2),
  :mod:`.cmaes` (CMA-ES through the ``cma`` package);
- :mod:`.backends` — evaluations in-process, in a local process pool, or as Ray tasks;
- :mod:`.campaign` — durable campaigns: history.jsonl, checkpoint, resume, best.json, plots.
"""

from .base import FAILED_COST, Optimizer, make_optimizer
from .space import ParameterSpace

__all__ = ["FAILED_COST", "Optimizer", "ParameterSpace", "make_optimizer"]
