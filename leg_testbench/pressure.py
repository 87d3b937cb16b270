"""Plantar pressure from a sole of sprung contact pads.

A sole is a grid of pads, each a small body on a slide joint normal to the sole with a spring and a
damper (the midsole column above it). The load a pad carries is its spring-damper force
``k q + b q̇`` (= -qfrc_passive on its joint), and its pressure is that load over the pad's share of
the sole area. :class:`SolePressure` reads all pads with one vectorised gather, and is a runner probe:
it writes ``pressure/<pad>`` [Pa] and the per-region mean pressure ``region/<name>`` [Pa] each tick.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import mujoco
import numpy as np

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

    def pad_pressures(self, data: mujoco.MjData, out: np.ndarray) -> None:
        np.multiply(data.qfrc_passive[self._dofs], self._scale, out=out)
        np.maximum(out, 0.0, out=out)  # a pad in the air with its damper extending carries no load

    def read(self, t: float, data: mujoco.MjData, out: np.ndarray) -> None:
        n = self._n_pad
        self.pad_pressures(data, out[:n])
        for k, (a, b) in enumerate(self._region_slices):
            out[n + k] = out[a:b].mean()
