"""leg_testbench: a MuJoCo testbench for lower-limb robots and assistive devices.

``run`` and ``describe`` are the Python entry points (see :mod:`leg_testbench.api`).
"""

from pathlib import Path as _Path

__version__ = "0.1.0"

# The repository keeps controllers/, experiments/ and models/ at its top level; pip installs them as
# leg_testbench.controllers, .experiments and .models (pyproject's package-dir). In a source checkout
# they sit beside this package, so its search path takes in the checkout's top folder too.
_here = _Path(__file__).resolve().parent
if not (_here / "controllers").is_dir() and (_here.parent / "controllers" / "__init__.py").is_file():
    __path__.append(str(_here.parent))  # noqa: F821 (a package's own __path__)

__all__ = ["describe", "run", "__version__"]


def __getattr__(name: str):
    # lazy, so that ``import leg_testbench`` (and the CLI's start) does not load MuJoCo
    if name in ("run", "describe"):
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module 'leg_testbench' has no attribute {name!r}")
