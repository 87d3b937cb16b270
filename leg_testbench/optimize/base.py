"""The ask/tell interface shared by all optimisers."""

from __future__ import annotations

import inspect
import math
from abc import ABC, abstractmethod
from typing import Any, Mapping

import numpy as np

from ..errors import BadInput
from .space import ParameterSpace

# The cost a failed evaluation (exception, NaN, divergence, timeout) gets: worse than any real cost,
# finite so that every optimiser (CMA-ES included) can rank it.
FAILED_COST = 1e30


class Optimizer(ABC):
    """Minimises a cost over a :class:`ParameterSpace`.

    ``ask()`` returns a population (n, dim) in physical units; ``tell(x, costs)`` reports their
    costs. The user's initial candidate ``x0`` is the first row of the first ``ask()``. All
    randomness comes from one seeded ``numpy.random.Generator``, so a pickled optimiser resumes
    exactly where it stopped.
    """

    name = ""

    def __init__(self, space: ParameterSpace, population: int, seed: int = 0, x0: np.ndarray | None = None):
        if population < 2:
            raise BadInput(f"--population must be at least 2, got {population}")
        self.space = space
        self.population = int(population)
        self.rng = np.random.default_rng(seed)
        self.x0 = space.clip(np.asarray(x0, dtype=float)) if x0 is not None else None
        self.generation = 0
        self.best_x: np.ndarray | None = None
        self.best_cost = np.inf

    @abstractmethod
    def ask(self) -> np.ndarray: ...

    @abstractmethod
    def tell(self, x: np.ndarray, costs: np.ndarray) -> None: ...

    def _track_best(self, x: np.ndarray, costs: np.ndarray) -> None:
        i = int(np.argmin(costs))
        if costs[i] < self.best_cost:
            self.best_cost, self.best_x = float(costs[i]), np.array(x[i], dtype=float)
        self.generation += 1

    def _exact_x0(self, x: np.ndarray) -> np.ndarray:
        """The first generation's first row is the user's x0 itself, not its unit-cube round trip."""
        if self.generation == 0 and self.x0 is not None:
            x[0] = self.x0
        return x

    def _initial_population(self) -> np.ndarray:
        x = self.space.uniform(self.rng, self.population)
        if self.x0 is not None:
            x[0] = self.x0
        return x


def _kind(name: str) -> type[Optimizer]:
    from .bbo import BBO
    from .cmaes import CMAES
    from .pso import PSO

    kinds = {"pso": PSO, "bbo": BBO, "cmaes": CMAES}
    if name not in kinds:
        raise BadInput(f"unknown optimizer {name!r}; optimizers: {', '.join(kinds)}")
    return kinds[name]


def optimizer_options(name: str, options: Mapping[str, Any]) -> dict[str, float | int]:
    """``--option KEY=VALUE`` strings checked against the optimiser's own keyword arguments (``sigma0``
    of CMA-ES, ``neighbours`` of PSO, ``elites`` of BBO, ...), as numbers of the declared type."""
    declared = {k: p for k, p in inspect.signature(_kind(name).__init__).parameters.items()
                if k not in ("self", "space", "population", "seed", "x0")}
    parsed: dict[str, float | int] = {}
    for key, value in options.items():
        if key not in declared:
            raise BadInput(f"--option {key}: {name} has no such option; its options: {', '.join(declared)}")
        whole = declared[key].default is None or isinstance(declared[key].default, int)
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise BadInput(f"--option {key}={value!r}: a number is needed") from None
        if not math.isfinite(number) or (whole and number != int(number)):
            raise BadInput(f"--option {key}={value!r}: a {'whole' if whole else 'finite'} number is needed")
        parsed[key] = int(number) if whole else number
    return parsed


def make_optimizer(name: str, space: ParameterSpace, population: int, seed: int = 0,
                   x0: np.ndarray | None = None, **options) -> Optimizer:
    return _kind(name)(space, population, seed=seed, x0=x0, **options)
