"""Biogeography-based optimisation as in seed 004 §4.2 and §4.5.

Rank-based migration rates (eq. 4.1): with rank f_i (1 = best) among n candidates,
immigration λ_i = f_i / n and emigration μ_i = 1 − λ_i. Each suitability index variable (SIV) of
candidate i is replaced, with probability λ_i, by that SIV of a candidate chosen with probability
proportional to μ (roulette). Then each SIV mutates with probability ``mutation`` to a uniform
value in its bounds (the seed does not give the rate: 0.04 is an estimate in the usual range of
Simon's BBO). The ``elites`` best candidates pass unchanged to the next generation.

Noisy costs (§4.5): a candidate that appears again (an elite, or one rebuilt by migration) has
its cost averaged over all its evaluations, so the best cost may rise from one generation to the
next, as on the robot.
"""

from __future__ import annotations

import numpy as np

from ..errors import BadInput
from .base import Optimizer
from .space import ParameterSpace


def migration_rates(costs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(rank, λ, μ) per candidate for eq. (4.1); rank 1 is the lowest cost (ties: first index)."""
    n = len(costs)
    rank = np.empty(n, dtype=int)
    rank[np.argsort(costs, kind="stable")] = np.arange(1, n + 1)
    immigration = rank / n
    return rank, immigration, 1.0 - immigration


class BBO(Optimizer):
    name = "bbo"

    def __init__(self, space: ParameterSpace, population: int = 40, seed: int = 0, x0: np.ndarray | None = None,
                 elites: int = 2, mutation: float = 0.04):
        super().__init__(space, population, seed, x0)
        if not 0 <= elites < population:
            raise BadInput(f"elites must be in [0, population), got {elites}")
        if not 0.0 <= mutation <= 1.0:
            raise BadInput(f"mutation probability must be in [0, 1], got {mutation}")
        self.elites, self.mutation = int(elites), float(mutation)
        self.x = self._initial_population()
        self._observed: dict[bytes, tuple[float, int]] = {}  # candidate -> (sum of costs, count)

    def ask(self) -> np.ndarray:
        return self.x.copy()

    def _averaged(self, x: np.ndarray, costs: np.ndarray) -> np.ndarray:
        out = np.empty(len(costs))
        for i, (row, cost) in enumerate(zip(x, costs)):
            key = np.asarray(row, dtype=float).tobytes()
            total, count = self._observed.get(key, (0.0, 0))
            total, count = total + float(cost), count + 1
            self._observed[key] = (total, count)
            out[i] = total / count
        return out

    def tell(self, x: np.ndarray, costs: np.ndarray) -> None:
        x = np.asarray(x, dtype=float)
        cost = self._averaged(x, np.asarray(costs, dtype=float))
        # Best so far is tracked on averaged costs, so a noisy lucky draw does not stick.
        self.best_cost = np.inf
        self._track_best(x, cost)
        rank, immigration, emigration = migration_rates(cost)
        order = np.argsort(cost, kind="stable")
        new = x.copy()
        p_source = emigration / emigration.sum() if emigration.sum() > 0 else np.full(len(x), 1.0 / len(x))
        for i in order[self.elites:]:
            migrate = self.rng.random(self.space.dim) < immigration[i]
            sources = self.rng.choice(len(x), size=self.space.dim, p=p_source)
            new[i, migrate] = x[sources[migrate], np.flatnonzero(migrate)]
            mutate = self.rng.random(self.space.dim) < self.mutation
            if mutate.any():
                new[i, mutate] = self.space.uniform(self.rng, 1)[0, mutate]
        self.x = new
