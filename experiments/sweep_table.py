"""The sweep's table, ``sweep.csv``: one row per run, appended as each run ends, read back typed.

Rows are appended and flushed one at a time while the sweep runs, so a sweep that is killed
leaves every finished run in the file (a half-written last line is dropped when it is read
back) and ``--resume`` can go on from it. When the sweep ends the file is rewritten with
its rows in case order. A row is keyed by object, grasp type, friction and controller.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from types import TracebackType
from typing import TextIO

COLUMNS = ("object", "grasp_type", "friction", "mass_kg", "controller", "success", "held",
           "lifted", "lift_mm", "slip_mm", "dropped", "peak_normal_n", "mean_normal_n", "released",
           "release_delay_s", "early_release", "crushed", "wall_s", "error")
TEXT = frozenset({"object", "grasp_type", "controller", "error"})
FLAGS = frozenset({"success", "held", "lifted", "dropped", "released", "early_release",
                   "crushed"})

Row = dict[str, object]
Key = tuple[str, str, float, str]


class TableError(Exception):
    """A file that is not a sweep table of these columns."""


def key(row: Row) -> Key:
    """What a row is the run of: object, grasp type, friction, controller."""
    friction = row["friction"]
    assert isinstance(friction, int | float)
    return str(row["object"]), str(row["grasp_type"]), float(friction), str(row["controller"])


def _line(row: Row) -> str:
    """One row as one CSV line (the error column is one line, so every row is one line)."""
    buffer = io.StringIO()
    csv.writer(buffer).writerow([row.get(name) for name in COLUMNS])
    return buffer.getvalue()


def _header() -> str:
    buffer = io.StringIO()
    csv.writer(buffer).writerow(COLUMNS)
    return buffer.getvalue()


def write_csv(rows: Iterable[Row], path: Path) -> None:
    """Write the table whole (through a temporary file, so a reader never sees half of it)."""
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", newline="", encoding="utf-8") as f:
        f.write(_header())
        f.writelines(_line(row) for row in rows)
    os.replace(tmp, path)


def _value(name: str, text: str) -> object:
    if name in TEXT:
        return text
    if name in FLAGS:
        if text not in ("True", "False"):
            raise ValueError(f"{name} is {text!r}, not True or False")
        return text == "True"
    return float(text)


def read_csv(path: Path) -> list[Row]:
    """The table's complete rows, typed as the sweep wrote them; a half-written last line
    (the sweep was killed while writing it) and rows that do not parse are left out."""
    data = path.read_bytes()
    reader = csv.reader(io.StringIO(data[:data.rfind(b"\n") + 1].decode(), newline=""))
    header = next(reader, None)
    if header is None:
        return []
    if tuple(header) != COLUMNS:
        raise TableError(f"{path} is not a sweep table: its columns are not "
                         f"{', '.join(COLUMNS)}")
    rows: list[Row] = []
    for fields in reader:
        if len(fields) != len(COLUMNS):
            continue
        try:
            rows.append({name: _value(name, value) for name, value in zip(COLUMNS, fields,
                                                                          strict=True)})
        except ValueError:
            continue
    return rows


def in_case_order(rows: Iterable[Row], order: Sequence[Key]) -> list[Row]:
    """The rows of ``order``'s keys in that order (the last row of a key wins), then any
    other rows as they came."""
    by_key: dict[Key, Row] = {}
    for row in rows:
        by_key[key(row)] = row
    ranked = [by_key.pop(k) for k in order if k in by_key]
    return ranked + list(by_key.values())


class Journal:
    """``sweep.csv`` open for appending: the rows kept from before, then each new row flushed
    as it is added."""

    def __init__(self, path: Path, kept: Sequence[Row] = ()) -> None:
        write_csv(kept, path)
        self._file: TextIO = path.open("a", newline="", encoding="utf-8")

    def add(self, row: Row) -> None:
        self._file.write(_line(row))
        self._file.flush()

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> Journal:
        return self

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 traceback: TracebackType | None) -> None:
        self.close()

