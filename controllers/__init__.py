"""Control laws, one module per law. Pure: no file I/O, no plotting, no MuJoCo data access.

`leg-testbench list` shows each module here with the first line of its docstring.
"""

from __future__ import annotations

import pkgutil
from importlib import import_module


def controller_descriptions() -> dict[str, str]:
    out = {}
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda i: i.name):
        doc = (import_module(f"{__name__}.{info.name}").__doc__ or "").strip()
        out[info.name] = doc.splitlines()[0] if doc else ""
    return out
