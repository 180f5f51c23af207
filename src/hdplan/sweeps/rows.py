"""A sweep's results file: JSON Lines rows, read back with a clear error for a damaged
one, and the keys of the runs already done (docs/sweeps.md).
"""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hdplan.errors import HdplanError
from hdplan.files import regular_file_or_none

if TYPE_CHECKING:
    pass


#: Bump when a row's meaning changes: rows of another format are not reused.
ROW_FORMAT = 1

#: Fields of a row that differ between two runs of the same task.
RUN_FIELDS = ("time", "worker", "versions")


class SweepFileError(HdplanError):
    """A results file that is not a sweep's JSON Lines rows (or is damaged mid-file)."""


# ---------------------------------------------------------------------------------
# The results file
# ---------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class RowsRead:
    """A results file read back.

    Attributes:
      rows: The complete rows, in file order.
      good_bytes: Length of the file's intact part (a damaged last line starts there).
      dropped: A damaged last line was found and will be redone ("" if none).
    """

    rows: tuple[dict[str, Any], ...]
    good_bytes: int
    dropped: str = ""


def read_rows(path: str | os.PathLike[str]) -> RowsRead:
    """Read a sweep's JSON Lines results.

    A last line that is incomplete (no newline: the writer was killed mid-line) or
    not JSON is reported in ``dropped``; its run is redone. A damaged line before
    the last is an error: rows after it could not be trusted to be what they say.
    So is a file whose first line is neither a row nor the start of one (it is not
    a sweep's results, and is never truncated).

    Raises:
      SweepFileError: A line before the last is not a row; or the file is not a
        sweep's results at all.
    """
    p = Path(path)
    if not p.exists():
        return RowsRead((), 0)
    kind = regular_file_or_none(p)
    if kind is not None:
        raise SweepFileError(f"{p} is {kind}, not a sweep's results file; give a .jsonl file")
    data = p.read_bytes()
    rows: list[dict[str, Any]] = []
    pos = 0
    lines = data.split(b"\n")
    for i, raw in enumerate(lines):
        last = i == len(lines) - 1
        if last and raw == b"":
            break
        row = _parse_row(raw)
        if row is None or last:  # last and non-empty: no newline after it
            ours = bool(rows) or raw.startswith(b'{"key":')  # a row, or our first row cut
            if ours and (last or all(not rest.strip() for rest in lines[i + 1 :])):
                why = "incomplete" if last else "not a JSON row"
                return RowsRead(tuple(rows), pos, f"line {i + 1} ({why}, {len(raw)} bytes)")
            raise SweepFileError(
                f"{p}: line {i + 1} is not a sweep result row ({_preview(raw)}); this file "
                "is damaged or is not a sweep's results: give another --out, or delete the "
                "damaged line to keep the other rows"
            )
        rows.append(row)
        pos += len(raw) + 1
    return RowsRead(tuple(rows), pos)


def _parse_row(raw: bytes) -> dict[str, Any] | None:
    try:
        row = json.loads(raw)
    except (ValueError, UnicodeDecodeError):
        return None
    if not isinstance(row, dict) or not isinstance(row.get("key"), str) or "status" not in row:
        return None
    return row


def _preview(raw: bytes) -> str:
    text = raw[:60].decode("utf-8", "replace")
    return repr(text + ("..." if len(raw) > 60 else ""))


def _done_keys(rows: Iterable[Mapping[str, Any]]) -> set[str]:
    """Keys of rows that need no rerun (an "error" row is run again)."""
    return {
        str(r["key"]) for r in rows if r.get("status") != "error" and r.get("format") == ROW_FORMAT
    }
