"""What `pip install .` installs: the repository's folders under the one name leg_testbench."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MAPPED = {"controllers": "leg_testbench.controllers", "experiments": "leg_testbench.experiments",
          "models": "leg_testbench.models"}


def installed_name(folder: Path) -> str:
    rel = folder.relative_to(ROOT).parts
    top = MAPPED.get(rel[0], rel[0])
    return ".".join((top,) + rel[1:])


def test_every_python_package_folder_is_installed_under_leg_testbench():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(config["packages"])
    on_disk = {installed_name(init.parent) for top in ("leg_testbench", *MAPPED)
               for init in (ROOT / top).rglob("__init__.py") if "__pycache__" not in init.parts}
    assert listed == on_disk
    assert all(name == "leg_testbench" or name.startswith("leg_testbench.") for name in listed)
    assert {k: v for k, v in config["package-dir"].items()} == {v: k for k, v in MAPPED.items()}


def test_the_engine_does_not_import_the_shipped_experiments_by_name():
    # the registry finds them through the leg_testbench.plugins entry point
    statement = re.compile(r"^\s*(from|import)\s+(leg_testbench\.|\.+)?experiments\b", re.M)
    for path in (ROOT / "leg_testbench").rglob("*.py"):
        assert not statement.search(path.read_text()), path
