"""Loaders for gait recordings: OpenSim ``.mot``/``.sto`` and CSV with a header row.

Both give a :class:`Table`: a time column and named numeric columns, as written in the file
(degrees stay degrees; ``in_degrees`` says what an OpenSim header declared). Malformed files are
:class:`~leg_testbench.errors.BadInput` naming the file and what is wrong, so the command line exits
with code 2.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import BadInput

__all__ = ["Table", "load_table", "load_opensim", "load_csv"]


@dataclass(frozen=True)
class Table:
    """A recording: ``time`` [s] strictly increasing, and columns by name (file units)."""

    path: str
    time: np.ndarray
    columns: dict[str, np.ndarray]
    in_degrees: bool | None = None  # OpenSim's header flag; None for CSV

    def __contains__(self, name: str) -> bool:
        return name in self.columns

    def column(self, name: str) -> np.ndarray:
        try:
            return self.columns[name]
        except KeyError:
            raise BadInput(f"{self.path}: no column {name!r}; columns: {', '.join(self.columns)}") from None

    def require(self, names: Sequence[str]) -> None:
        missing = [n for n in names if n not in self.columns]
        if missing:
            raise BadInput(f"{self.path}: missing column(s) {', '.join(missing)}; "
                           f"columns: {', '.join(self.columns)}")

    def window(self, t0: float, t1: float) -> "Table":
        """Rows with t0 <= time <= t1."""
        keep = (self.time >= t0) & (self.time <= t1)
        return Table(self.path, self.time[keep], {k: v[keep] for k, v in self.columns.items()}, self.in_degrees)


def load_table(path: str | Path) -> Table:
    """OpenSim (.mot/.sto, or any file with an ``endheader`` line) or CSV, chosen by content."""
    path = Path(path)
    text = _read(path)
    if any(line.strip().lower() == "endheader" for line in text.splitlines()[:200]):
        return _parse_opensim(path, text)
    if path.suffix.lower() in (".mot", ".sto"):
        raise BadInput(f"{path}: an OpenSim file needs a header block ending in 'endheader'")
    return _parse_csv(path, text)


def load_opensim(path: str | Path) -> Table:
    path = Path(path)
    return _parse_opensim(path, _read(path))


def load_csv(path: str | Path) -> Table:
    path = Path(path)
    return _parse_csv(path, _read(path))


def _read(path: Path) -> str:
    if not path.is_file():
        raise BadInput(f"gait file not found: {path}")
    try:
        return path.read_text()
    except UnicodeDecodeError:
        raise BadInput(f"{path}: not a text file") from None


def _parse_opensim(path: Path, text: str) -> Table:
    lines = text.splitlines()
    end = next((i for i, line in enumerate(lines) if line.strip().lower() == "endheader"), None)
    if end is None:
        raise BadInput(f"{path}: an OpenSim file needs a header block ending in 'endheader'")
    in_degrees = None
    for line in lines[:end]:
        key, sep, value = line.partition("=")
        if sep and key.strip().lower() == "indegrees":
            in_degrees = value.strip().lower() == "yes"
    body = [line for line in lines[end + 1:] if line.strip()]
    if not body:
        raise BadInput(f"{path}: no column names after 'endheader'")
    names = body[0].split()
    rows = [line.split() for line in body[1:]]
    return _table(path, names, rows, in_degrees, first_data_line=end + 3)


def _parse_csv(path: Path, text: str) -> Table:
    lines = [line for line in text.splitlines() if line.strip() and not line.lstrip().startswith("#")]
    if not lines:
        raise BadInput(f"{path}: empty file")
    dialect = "excel-tab" if "\t" in lines[0] and "," not in lines[0] else "excel"
    reader = list(csv.reader(lines, dialect=dialect))
    names = [n.strip() for n in reader[0]]
    if all(is_number(n) for n in names):
        raise BadInput(f"{path}: the first row must name the columns (a header), got numbers")
    return _table(path, names, [[c.strip() for c in r] for r in reader[1:]], None, first_data_line=2)


def _table(path: Path, names: list[str], rows: list[list[str]], in_degrees: bool | None,
           first_data_line: int) -> Table:
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise BadInput(f"{path}: duplicate column name(s) {', '.join(dup)}")
    if not rows:
        raise BadInput(f"{path}: no data rows")
    values = np.empty((len(rows), len(names)))
    for i, row in enumerate(rows):
        if len(row) != len(names):
            raise BadInput(f"{path}: data row {i + 1} (line ~{first_data_line + i}) has {len(row)} values, "
                           f"the header names {len(names)} columns")
        try:
            values[i] = [float(x) for x in row]
        except ValueError:
            bad = next(x for x in row if not is_number(x))
            raise BadInput(f"{path}: data row {i + 1} (line ~{first_data_line + i}): {bad!r} is not a number") from None
    if not np.all(np.isfinite(values)):
        raise BadInput(f"{path}: non-finite values (nan/inf) in the data")
    time_col = next((i for i, n in enumerate(names) if n.lower() in ("time", "time_s", "t")), 0)
    time = values[:, time_col]
    if time.size < 2 or np.any(np.diff(time) <= 0):
        raise BadInput(f"{path}: column {names[time_col]!r} (time) must increase strictly over at least two rows")
    columns = {n: values[:, i].copy() for i, n in enumerate(names) if i != time_col}
    return Table(str(path), time.copy(), columns, in_degrees)


def is_number(text: str) -> bool:
    """True for text float() reads (header detection in the file loaders)."""
    try:
        float(text)
    except ValueError:
        return False
    return True
