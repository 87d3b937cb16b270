"""Plantar pressure from a sole of sprung contact pads.

A sole is a grid of pads, each a small body on a slide joint normal to the sole with a spring and a
damper (the midsole column above it). The load a pad carries is its spring-damper force
``k q + b q̇`` (= -qfrc_passive on its joint), and its pressure is that load over the pad's share of
the sole area. :class:`SolePressure` reads all pads with one vectorised gather, and is a runner probe:
it writes ``pressure/<pad>`` [Pa] and the per-region mean pressure ``region/<name>`` [Pa] each tick, and
keeps the total load through the pads [N] in ``load``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import mujoco
import numpy as np
from numba import njit

from . import kernels
from .errors import BadInput

__all__ = ["SolePressure"]


class SolePressure:
    """Pressure map of a pad sole. ``regions``: region name -> pad joint names; ``pad_area`` [m²]."""

    def __init__(self, model: mujoco.MjModel, regions: Mapping[str, Sequence[str]], pad_area: float):
        if not pad_area > 0:
            raise BadInput(f"pad area must be > 0, got {pad_area}")
        self.regions = {r: tuple(p) for r, p in regions.items()}
        self.pads = tuple(p for pads in self.regions.values() for p in pads)
        dofs = []
        for pad in self.pads:
            j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, pad)
            if j < 0:
                raise BadInput(f"sole pad joint {pad!r} not in the model")
            dofs.append(int(model.jnt_dofadr[j]))
        self._dofs = np.array(dofs, dtype=np.intp)
        self._scale = -1.0 / pad_area
        n_pad = len(self.pads)
        self._region_slices = []
        start = 0
        for pads in self.regions.values():
            self._region_slices.append((start, start + len(pads)))
            start += len(pads)
        self.names = tuple(f"pressure/{p}" for p in self.pads) + tuple(f"region/{r}" for r in self.regions)
        self._n_pad = n_pad
        self.pad_area = pad_area
        # region means and the total load [N] in one matrix product per tick (no per-region np.mean)
        self._reduce = np.zeros((len(self.regions) + 1, n_pad))
        for k, (a, b) in enumerate(self._region_slices):
            self._reduce[k, a:b] = 1.0 / (b - a)
        self._reduce[-1, :] = pad_area
        self._buf = np.zeros(n_pad)
        self._reduced = np.zeros(len(self.regions) + 1)  # region means, then the total load through the pads [N]
        self._dofs64 = self._dofs.astype(np.int64)

    @property
    def load(self) -> float:
        """The total load through the pads at the last read() [N]."""
        return float(self._reduced[-1])

    def pad_pressures(self, data: mujoco.MjData, out: np.ndarray) -> None:
        data.qfrc_passive.take(self._dofs, out=self._buf)  # the method: np.take adds two Python frames
        np.multiply(self._buf, self._scale, out=self._buf)
        np.maximum(self._buf, 0.0, out=out)  # a pad in the air with its damper extending carries no load

    def read(self, t: float, data: mujoco.MjData, out: np.ndarray) -> None:
        if kernels.enabled():
            _sole_read(data.qfrc_passive, self._dofs64, self._scale, self._reduce, self._reduced, out, 0)
            return
        n = self._n_pad  # the reference: numpy (its np.dot may sum in another order than the kernel)
        pads = out[:n]
        self.pad_pressures(data, pads)
        np.dot(self._reduce, pads, out=self._reduced)
        out[n:] = self._reduced[:-1]

    def compiled(self, model: mujoco.MjModel, data: mujoco.MjData, start: int, stop: int):
        """:meth:`read` as a compiled-loop part (leg_testbench.compiled)."""
        from .compiled import Call

        return (Call(_sole_probe, (data.qfrc_passive, self._dofs64, self._scale, self._reduce, self._reduced, start)),)


@njit(cache=True)
def _sole_read(qfrc_passive, dofs, scale, reduce, reduced, out, start):
    """SolePressure.read: each pad's pressure (its spring-damper load over its area, none in tension),
    then the region means and the total load (rows of ``reduce``) summed in pad order."""
    n = dofs.shape[0]
    for i in range(n):
        x = qfrc_passive[dofs[i]] * scale
        out[start + i] = x if (x >= 0.0 or x != x) else 0.0  # np.maximum(x, 0.0), NaN kept
    m = reduce.shape[0]
    for k in range(m):
        total = 0.0
        for i in range(n):
            total += reduce[k, i] * out[start + i]
        reduced[k] = total
    for k in range(m - 1):
        out[start + n + k] = reduced[k]


@njit(cache=True)
def _sole_probe(t, row, qfrc_passive, dofs, scale, reduce, reduced, start):
    _sole_read(qfrc_passive, dofs, scale, reduce, reduced, row, start)
