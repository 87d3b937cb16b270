"""CMA-ES through the ``cma`` package (Hansen's reference implementation), in the unit cube."""

from __future__ import annotations

import numpy as np

from ..errors import BadInput
from .base import Optimizer
from .space import ParameterSpace


class _StandardNormal:
    """cma's ``randn(d0, d1, ...)`` option, drawn from a numpy Generator (picklable)."""

    def __init__(self, rng: np.random.Generator):
        self.rng = rng

    def __call__(self, *shape: int) -> np.ndarray:
        return self.rng.standard_normal(shape)


class CMAES(Optimizer):
    name = "cmaes"

    def __init__(self, space: ParameterSpace, population: int = 12, seed: int = 0, x0: np.ndarray | None = None,
                 sigma0: float = 0.25):
        import cma

        super().__init__(space, population, seed, x0)
        if not 0.0 < sigma0 <= 1.0:
            raise BadInput(f"sigma0 (CMA-ES's initial step, a fraction of each bound's range) must be in (0, 1], "
                           f"got {sigma0}")
        start = space.to_unit(self.x0) if self.x0 is not None else np.full(space.dim, 0.5)
        options = {"bounds": [0.0, 1.0], "popsize": self.population, "seed": int(seed) + 1,  # cma: 0 = random
                   "verbose": -9, "verb_disp": 0, "verb_log": 0, "CMA_stds": None,
                   # sample from our generator, which is pickled with the optimiser, so that a
                   # resumed campaign asks for exactly the candidates an uninterrupted one would
                   "randn": _StandardNormal(self.rng)}
        self.es = cma.CMAEvolutionStrategy(start.tolist(), sigma0, options)
        if self.x0 is not None:
            self.es.inject([start], force=True)  # the initial candidate is evaluated first
        self._asked: list | None = None

    def ask(self) -> np.ndarray:
        if self._asked is None:
            self._asked = self.es.ask()
        return self._exact_x0(self.space.from_unit(np.array(self._asked)))

    def tell(self, x: np.ndarray, costs: np.ndarray) -> None:
        costs = np.asarray(costs, dtype=float)
        self.es.tell(self._asked, costs.tolist())
        self._asked = None
        self._track_best(x, costs)
