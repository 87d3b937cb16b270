"""Control laws, one module per law. Pure: no file I/O, no plotting, no MuJoCo data access.

`leg-testbench list` shows each module here with the first sentence of its docstring.
"""

from __future__ import annotations

import pkgutil
import re
from importlib import import_module


_ABBREVIATIONS = {"eq", "eqs", "fig", "figs", "ref", "refs", "al", "e.g", "i.e", "vs", "cf", "no"}


def first_sentence(doc: str) -> str:
    """A docstring's first sentence, whole, however it is wrapped (not cut at "eq. 2" or "Fig. 4")."""
    text = " ".join(doc.split())
    for match in re.finditer(r"\.\s+(?=[A-Z])", text):
        word = text[: match.start()].rsplit(" ", 1)[-1].lstrip("(").lower()
        if word not in _ABBREVIATIONS:
            return text[: match.start() + 1]
    return text


def controller_descriptions() -> dict[str, str]:
    out = {}
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda i: i.name):
        out[info.name] = first_sentence(import_module(f"{__name__}.{info.name}").__doc__ or "")
    return out
