"""Particle swarm optimisation with a ring (local-best) neighbourhood.

Each particle follows its own best and the best of its ``neighbours`` nearest particles on a ring
(seed 002 §4.2: population 50, neighbours 20, 50 generations). Coefficients are Clerc's
constriction values (w = 0.7298, c1 = c2 = 1.49618), the common default for this topology.
Positions live in the unit cube; a particle that leaves it is put back on the face and that
velocity component is zeroed.
"""

from __future__ import annotations

import numpy as np

from ..errors import BadInput
from .base import Optimizer
from .space import ParameterSpace


class PSO(Optimizer):
    name = "pso"

    def __init__(self, space: ParameterSpace, population: int = 50, seed: int = 0, x0: np.ndarray | None = None,
                 neighbours: int | None = None, inertia: float = 0.7298, cognitive: float = 1.49618,
                 social: float = 1.49618, max_speed: float = 0.5):
        super().__init__(space, population, seed, x0)
        # The seed's 20 of 50; for small swarms the same fraction, at least 2.
        self.neighbours = int(neighbours if neighbours is not None else max(2, round(0.4 * population)))
        if not 1 <= self.neighbours <= population:
            raise BadInput(f"neighbours must be in [1, population], got {self.neighbours}")
        self.inertia, self.cognitive, self.social, self.max_speed = inertia, cognitive, social, max_speed
        self.u = space.to_unit(self._initial_population())
        self.v = (self.rng.random(self.u.shape) - 0.5) * 0.2
        self.pbest_u = self.u.copy()
        self.pbest_cost = np.full(population, np.inf)
        offsets = np.arange(self.neighbours) - (self.neighbours - 1) // 2
        self._ring = (np.arange(population)[:, None] + offsets[None, :]) % population

    def ask(self) -> np.ndarray:
        return self._exact_x0(self.space.from_unit(self.u))

    def tell(self, x: np.ndarray, costs: np.ndarray) -> None:
        costs = np.asarray(costs, dtype=float)
        better = costs < self.pbest_cost
        self.pbest_cost[better] = costs[better]
        self.pbest_u[better] = self.space.to_unit(x)[better]
        self._track_best(x, costs)
        # local best of each particle's ring neighbourhood
        lbest = self.pbest_u[self._ring[np.arange(self.population), np.argmin(self.pbest_cost[self._ring], axis=1)]]
        r1, r2 = self.rng.random(self.u.shape), self.rng.random(self.u.shape)
        self.v = (self.inertia * self.v + self.cognitive * r1 * (self.pbest_u - self.u)
                  + self.social * r2 * (lbest - self.u))
        np.clip(self.v, -self.max_speed, self.max_speed, out=self.v)
        self.u = self.u + self.v
        outside = (self.u < 0.0) | (self.u > 1.0)
        self.v[outside] = 0.0
        np.clip(self.u, 0.0, 1.0, out=self.u)
