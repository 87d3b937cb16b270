"""Switch between the compiled per-step kernels and their plain reference implementations.

The engine's hot paths (sensor sampling, SEA torque loops, muscle steps) run as numba kernels; each
keeps a readable numpy/Python reference of the same computation. Tests run both and compare
(kernel = reference within 1e-12); ``with reference_implementations():`` runs an experiment on the
references, e.g. to check a kernel or to time what it saves. Devices and sensor suites read the
switch when they are built or reset.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

_use_kernels = True
_compiled_loop = True


def enabled() -> bool:
    """True when the compiled kernels are in use (the default)."""
    return _use_kernels


@contextmanager
def reference_implementations() -> Iterator[None]:
    """Within the block, newly built or reset devices and sensors use their reference code."""
    global _use_kernels
    previous, _use_kernels = _use_kernels, False
    try:
        yield
    finally:
        _use_kernels = previous


def compiled_loop() -> bool:
    """True when the runner may run its loop as one compiled kernel (leg_testbench.compiled): with
    the kernels on, unless :func:`python_loop` is in force."""
    return _use_kernels and _compiled_loop


@contextmanager
def python_loop() -> Iterator[None]:
    """Within the block, runners step in Python (the compiled parts still run as kernels): what the
    compiled loop is tested against."""
    global _compiled_loop
    previous, _compiled_loop = _compiled_loop, False
    try:
        yield
    finally:
        _compiled_loop = previous
