"""The result table of a sweep: a CSV file that grows one row per finished job.

Format
------
``TABLE.csv`` has a header row, the sweep's key columns (the job's parameters) and then
its result columns, and one row per finished job, in the order the jobs finished. Every
row is written whole and flushed to disk (``fsync``) as soon as its job is done, so an
interrupted sweep leaves a valid table of what it finished. Floats are written with
``repr`` (they read back bit for bit), booleans as ``true``/``false``, ``None`` and NaN as
an empty field and ``nan``.

``TABLE.csv.json`` (the *sidecar*) names the sweep that writes the table: the analysis,
its definition (robot, gait, grid, …), the columns and the number of jobs. ``--resume``
(``resume=True``) accepts a table only when its sidecar names the same sweep and each of
its rows is one of the sweep's jobs, once; it keeps the complete rows, drops a last line
cut short by an interruption, and the sweep then skips every job whose key is in the
table. The result cells are not re-checked: a table edited by hand is trusted there.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Collection, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from rabbit_pin.exceptions import ResultFileError

#: Largest table that ``resume`` reads [bytes].
MAX_TABLE_BYTES = 256 * 2**20


def format_value(value: Any) -> str:
    """The CSV text of one value (module docstring)."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):  # NumPy's float64 too
        return "nan" if math.isnan(value) else repr(float(value))
    if hasattr(value, "item") and not isinstance(value, str):  # NumPy scalars
        return format_value(value.item())
    return str(value)


def sidecar_of(table: Path) -> Path:
    """The sidecar of the table ``table``: ``TABLE.csv.json`` (module docstring)."""
    return table.with_name(table.name + ".json")


def key_of(values: Mapping[str, Any], columns: Sequence[str]) -> tuple[str, ...]:
    """The key of a row: the text of its key columns."""
    return tuple(format_value(values[c]) for c in columns)


class ResultTable:
    """A sweep's CSV table and its sidecar (module docstring).

    Parameters
    ----------
    path
        The CSV file.
    columns
        Key columns, then result columns.
    key_columns
        How many of ``columns`` form the key.
    sweep
        The sidecar's content: what sweep this is (JSON-serialisable).
    resume
        Keep the rows of an existing table of the same sweep; otherwise start anew.
    keys
        The keys of the sweep's jobs (:func:`key_of`); with ``resume``, a row whose key is
        not one of them is refused. ``None``: not checked.

    Raises
    ------
    ResultFileError
        The file cannot be written, or (``resume``) it belongs to another sweep, has
        another header, a row of another length, a row of a job not in the sweep or a job
        twice, or cannot be read.
    """

    def __init__(
        self,
        path: Path,
        columns: Sequence[str],
        key_columns: int,
        sweep: Mapping[str, Any],
        resume: bool = False,
        keys: Collection[tuple[str, ...]] | None = None,
    ) -> None:
        self.path = Path(path)
        self.sidecar = sidecar_of(self.path)
        self.columns = tuple(columns)
        self.key_columns = self.columns[:key_columns]
        self.sweep = json.loads(json.dumps(dict(sweep)))
        self.done: dict[tuple[str, ...], dict[str, str]] = {}
        self._keys = None if keys is None else frozenset(keys)
        if resume and self.path.exists():
            self._read_existing()
        else:
            self._start()
        try:
            self._file = open(self.path, "a", newline="", encoding="utf-8")  # noqa: SIM115
        except OSError as exc:
            raise ResultFileError(f"cannot write the table {str(self.path)!r}: {exc}") from None

    # --- opening ---------------------------------------------------------------------------
    def _start(self) -> None:
        try:
            self.sidecar.write_text(json.dumps(self.sweep, indent=1) + "\n", encoding="utf-8")
            with open(self.path, "w", newline="", encoding="utf-8") as f:
                csv.writer(f).writerow(self.columns)
                f.flush()
                os.fsync(f.fileno())
        except OSError as exc:
            raise ResultFileError(f"cannot write the table {str(self.path)!r}: {exc}") from None

    def _read_existing(self) -> None:
        where = str(self.path)
        try:
            recorded = json.loads(self.sidecar.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise ResultFileError(
                f"cannot resume {where!r}: its sidecar {str(self.sidecar)!r} is missing or "
                f"unreadable ({exc})"
            ) from None
        if recorded != self.sweep:
            changed = sorted(
                k for k in set(recorded) | set(self.sweep) if recorded.get(k) != self.sweep.get(k)
            ) if isinstance(recorded, dict) else ["everything"]
            raise ResultFileError(
                f"cannot resume {where!r}: it was made by another sweep (differs in "
                f"{', '.join(changed)}); use another table or drop --resume"
            )
        try:
            if self.path.stat().st_size > MAX_TABLE_BYTES:
                raise ResultFileError(f"cannot resume {where!r}: larger than {MAX_TABLE_BYTES} B")
            raw = self.path.read_bytes().decode("utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise ResultFileError(f"cannot resume {where!r}: {exc}") from None
        complete = raw[: raw.rfind("\n") + 1]  # a line cut short by an interruption goes
        rows = list(csv.reader(io.StringIO(complete)))
        if not rows or tuple(rows[0]) != self.columns:
            raise ResultFileError(
                f"cannot resume {where!r}: its header is not {','.join(self.columns)}"
            )
        for line, row in enumerate(rows[1:], start=2):
            if len(row) != len(self.columns):
                raise ResultFileError(f"cannot resume {where!r}: a row of {len(row)} fields")
            values = dict(zip(self.columns, row, strict=True))
            key = key_of(values, self.key_columns)
            if self._keys is not None and key not in self._keys:
                raise ResultFileError(
                    f"cannot resume {where!r}: line {line} is a job this sweep does not have "
                    f"({', '.join(self.key_columns)} = {', '.join(key)}); use another table "
                    "or drop --resume"
                )
            if key in self.done:
                raise ResultFileError(
                    f"cannot resume {where!r}: line {line} repeats a job "
                    f"({', '.join(self.key_columns)} = {', '.join(key)}); use another table "
                    "or drop --resume"
                )
            self.done[key] = values
        if len(complete) != len(raw):
            try:
                with open(self.path, "r+", encoding="utf-8") as f:
                    f.truncate(len(complete.encode("utf-8")))
            except OSError as exc:
                raise ResultFileError(f"cannot resume {where!r}: {exc}") from None

    # --- writing ---------------------------------------------------------------------------
    def write(self, rows: Iterable[Mapping[str, Any]]) -> None:
        """Append finished rows, whole, and flush them to disk."""
        buffer = io.StringIO()
        writer = csv.writer(buffer)
        for row in rows:
            text = [format_value(row.get(c)) for c in self.columns]
            writer.writerow(text)
            values = dict(zip(self.columns, text, strict=True))
            self.done[key_of(values, self.key_columns)] = values
        try:
            self._file.write(buffer.getvalue())
            self._file.flush()
            os.fsync(self._file.fileno())
        except OSError as exc:
            raise ResultFileError(f"cannot write the table {str(self.path)!r}: {exc}") from None

    def close(self) -> None:
        """Close the file."""
        self._file.close()

    def __enter__(self) -> ResultTable:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def read_table(path: Path) -> list[dict[str, str]]:
    """The rows of a table as text, in file order (complete lines only).

    Raises
    ------
    ResultFileError
        It cannot be read.
    """
    try:
        raw = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ResultFileError(f"cannot read the table {str(path)!r}: {exc}") from None
    rows = list(csv.DictReader(io.StringIO(raw[: raw.rfind("\n") + 1])))
    return [dict(r) for r in rows]
