"""A bounded box of named parameters, with the unit-cube mapping optimisers work in."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import BadInput


@dataclass(frozen=True)
class ParameterSpace:
    names: tuple[str, ...]
    low: np.ndarray
    high: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "low", np.asarray(self.low, dtype=float))
        object.__setattr__(self, "high", np.asarray(self.high, dtype=float))
        if not (len(self.names) == self.low.size == self.high.size) or not self.names:
            raise BadInput("a parameter space needs one (low, high) pair per name, and at least one name")
        if np.any(~np.isfinite(self.low)) or np.any(~np.isfinite(self.high)) or np.any(self.high <= self.low):
            bad = [n for n, lo, hi in zip(self.names, self.low, self.high) if not lo < hi]
            raise BadInput(f"parameter bounds must be finite with low < high: {bad}")

    @classmethod
    def from_bounds(cls, bounds: Mapping[str, tuple[float, float]]) -> "ParameterSpace":
        names = tuple(bounds)
        return cls(names, np.array([bounds[n][0] for n in names]), np.array([bounds[n][1] for n in names]))

    @property
    def dim(self) -> int:
        return len(self.names)

    def to_unit(self, x: np.ndarray) -> np.ndarray:
        return (np.asarray(x, dtype=float) - self.low) / (self.high - self.low)

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        return self.low + np.clip(u, 0.0, 1.0) * (self.high - self.low)

    def clip(self, x: np.ndarray) -> np.ndarray:
        return np.clip(x, self.low, self.high)

    def uniform(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return self.low + rng.random((n, self.dim)) * (self.high - self.low)

    def to_dict(self, x: Sequence[float]) -> dict[str, float]:
        return {n: float(v) for n, v in zip(self.names, x)}

    def from_dict(self, values: Mapping[str, float]) -> np.ndarray:
        missing = [n for n in self.names if n not in values]
        if missing:
            raise BadInput(f"initial candidate lacks {missing}")
        x = np.array([float(values[n]) for n in self.names])
        outside = [n for n, v, lo, hi in zip(self.names, x, self.low, self.high) if not lo <= v <= hi]
        if outside:
            raise BadInput(f"initial candidate outside the bounds for {outside}")
        return x
