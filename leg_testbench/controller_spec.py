"""A user's controller by name: ``path/to/file.py:NAME``, ``package.module:NAME`` or ``default``.

NAME is a class or a function. It is called with one argument, the slot's
:class:`~leg_testbench.control.ControllerContext`, or with none if it takes none, and must return
an object with the Controller protocol (``period``, ``reset(io)``, ``step(t, y)``, ``signals()``).
Every mistake here is bad input (exit 2) with one line naming it.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import inspect
import re
import sys
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from .control import ControllerContext
from .errors import BadInput

DEFAULT = "default"
_SLOT_PREFIX = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)=(.+)$")
PROTOCOL = ("period", "reset", "step", "signals")


def parse_assignments(items: list[str] | tuple[str, ...], main_slot: str) -> dict[str, str]:
    """``--controller [SLOT=]SPEC`` options (each may hold several, comma-separated) -> slot -> SPEC."""
    chosen: dict[str, str] = {}
    for item in items:
        for part in item.split(","):
            part = part.strip()
            if not part:
                raise BadInput(f"--controller expects [SLOT=]SPEC, got {item!r}")
            match = _SLOT_PREFIX.match(part)
            slot, spec = (match.group(1), match.group(2).strip()) if match else (main_slot, part)
            if slot in chosen:
                raise BadInput(f"--controller names slot {slot!r} twice")
            chosen[slot] = spec
    return chosen


def load(spec: str) -> Callable:
    """The class or function a SPEC names."""
    if spec == DEFAULT:
        raise ValueError("'default' names the shipped controller, not an object")
    target, sep, name = spec.rpartition(":")
    if not sep or not target or not name.isidentifier():
        raise BadInput(f"controller {spec!r}: expected path/to/file.py:NAME, package.module:NAME or 'default'")
    if target.endswith(".py") or "/" in target or "\\" in target:
        module = _load_file(Path(target), spec)
    else:
        try:
            module = importlib.import_module(target)
        except ModuleNotFoundError as exc:
            raise BadInput(f"controller {spec!r}: no module {exc.name!r}") from None
        except SyntaxError as exc:
            raise BadInput(f"controller {spec!r}: syntax error at {exc.filename}:{exc.lineno}: {exc.msg}") from None
        except Exception as exc:  # noqa: BLE001 - the user's module failed to import
            raise BadInput(f"controller {spec!r}: importing {target} failed: {type(exc).__name__}: {exc}") from None
    obj = getattr(module, name, None)
    if obj is None:
        found = sorted(k for k, v in vars(module).items() if callable(v) and not k.startswith("_")
                       and getattr(v, "__module__", None) == module.__name__)
        raise BadInput(f"controller {spec!r}: {target} has no {name!r}; it defines: {', '.join(found) or 'nothing callable'}")
    if not callable(obj):
        raise BadInput(f"controller {spec!r}: {name!r} is not a class or function")
    return obj


def _load_file(path: Path, spec: str):
    if not path.is_file():
        raise BadInput(f"controller {spec!r}: file not found: {path}")
    resolved = path.resolve()
    # one module per file, under a stable name (so worker processes and pickling find it again)
    module_name = f"leg_testbench_user.{resolved.stem}_{hashlib.sha1(str(resolved).encode()).hexdigest()[:8]}"
    if module_name in sys.modules:
        return sys.modules[module_name]
    loader_spec = importlib.util.spec_from_file_location(module_name, resolved)
    if loader_spec is None or loader_spec.loader is None:
        raise BadInput(f"controller {spec!r}: cannot load {path} as Python")
    module = importlib.util.module_from_spec(loader_spec)
    sys.modules[module_name] = module
    try:
        loader_spec.loader.exec_module(module)
    except SyntaxError as exc:
        del sys.modules[module_name]
        raise BadInput(f"controller {spec!r}: syntax error at {exc.filename}:{exc.lineno}: {exc.msg}") from None
    except Exception as exc:  # noqa: BLE001 - the user's file failed at import
        del sys.modules[module_name]
        raise BadInput(f"controller {spec!r}: importing {path} failed: {type(exc).__name__}: {exc}") from None
    return module


def describe_spec(value: Any) -> str:
    """How summary.json names a slot's controller: the SPEC string, or module:qualname of an object."""
    if isinstance(value, str):
        return value
    return f"{getattr(value, '__module__', '?')}:{getattr(value, '__qualname__', type(value).__name__)}"


def build(value: Any, ctx: ControllerContext) -> Any:
    """A slot's controller from a SPEC string, a class or function, or 'default'."""
    if value is None or value == DEFAULT:
        return ctx.default()
    factory = load(value) if isinstance(value, str) else value
    label = describe_spec(value)
    if not callable(factory):
        raise BadInput(f"controller {label!r} for slot {ctx.slot!r} is not a class or function")
    try:
        takes_context = _takes_one_argument(factory)
    except (TypeError, ValueError):
        takes_context = True
    controller = factory(ctx) if takes_context else factory()
    missing = [attr for attr in PROTOCOL if not hasattr(controller, attr)]
    if missing:
        raise BadInput(f"controller {label!r} for slot {ctx.slot!r} returned {type(controller).__name__}, "
                       f"which lacks {', '.join(missing)} of the Controller protocol (period, reset, step, signals)")
    try:
        period = float(controller.period)
    except (TypeError, ValueError):
        raise BadInput(f"controller {label!r}: period must be a number of seconds, got {controller.period!r}") from None
    if not period > 0 or period != period or period == float("inf"):
        raise BadInput(f"controller {label!r}: period must be > 0 s, got {controller.period!r}")
    return controller


def _takes_one_argument(factory: Callable) -> bool:
    signature = inspect.signature(factory)
    params = [p for p in signature.parameters.values()
              if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD, p.VAR_POSITIONAL)]
    return bool(params)


def as_assignments(controller: Any, main_slot: str) -> Mapping[str, Any]:
    """The Python API's ``controller=`` (a SPEC, a class/function, or a slot -> either dict)."""
    if controller is None:
        return {}
    if isinstance(controller, Mapping):
        return dict(controller)
    if isinstance(controller, str):
        return parse_assignments([controller], main_slot)
    return {main_slot: controller}
