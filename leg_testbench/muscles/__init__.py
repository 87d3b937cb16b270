"""Virtual muscles: Hill-type muscle–tendon units vectorised over a model's muscles.

- ``params``: parameter sets as plain data (GH2010 table, the seed-002 VMR leg set) and geometry;
- ``gh``: Geyer–Herr formulation, explicit with N substeps per control period (numba);
- ``vmr``: seed-002 implicit formulation with the first-order Rosenbrock step (numba);
- ``reference``: the same equations in plain numpy, to check the kernels;
- ``scaling``: dynamic scaling to a robot's size and mass.
"""

from .gh import GHMuscles
from .params import GH_DELAYS, GH_MUSCLES, VMR_MUSCLES, Geometry, HillParams, VMRParams, gh_leg_muscles, vmr_leg_muscles
from .scaling import ScaleFactors, scale_factors, scale_hill, scale_vmr
from .vmr import VMRMuscles

__all__ = ["GHMuscles", "VMRMuscles", "HillParams", "Geometry", "VMRParams", "gh_leg_muscles", "vmr_leg_muscles",
           "GH_MUSCLES", "GH_DELAYS", "VMR_MUSCLES", "ScaleFactors", "scale_factors", "scale_hill", "scale_vmr"]
