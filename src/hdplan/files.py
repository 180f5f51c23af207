"""Writing output files atomically: a temporary name in the same folder, then os.replace.

A re-run that fails half-way never leaves a half-written file under the final name.
A run that is killed (kill -9) leaves its temporary file behind; the next write into
the same folder removes it (:func:`remove_stale_temporaries`).
"""

from __future__ import annotations

import contextlib
import os
import re
import secrets
import time
from collections.abc import Iterator
from pathlib import Path

__all__ = ["atomic_output", "remove_stale_temporaries", "write_text"]

# Temporary names: ".<stem>.<pid>-<8 hex>.tmp<suffix>", the pid of the writing process.
_TMP = re.compile(r"^\..*\.(\d+)-[0-9a-f]{8}\.tmp(\.[^.]*)?$")
# A temporary file untouched this long whose writer is gone is stale [s].
STALE_AFTER = 60.0


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; move it into place when the block ends.

    The temporary file keeps ``path``'s suffix (writers pick the format from it)
    and starts with a dot. If the block raises, the temporary file is removed and
    nothing appears under ``path`` (an older file there is left untouched).

    Args:
      path: The final file name; its folder is created if needed.
    """
    final = Path(path)
    folder = final.parent if str(final.parent) else Path(".")
    folder.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(folder)
    while True:
        tmp = folder / f".{final.stem}.{os.getpid()}-{secrets.token_hex(4)}.tmp{final.suffix}"
        try:
            # Mode 0o666 less the umask, like any new file (mkstemp would make it 0o600).
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
            break
        except FileExistsError:
            continue
    try:
        yield tmp
        os.replace(tmp, final)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise


def remove_stale_temporaries(folder: str | os.PathLike[str]) -> list[Path]:
    """Remove the temporary files of killed writers from a folder; return them.

    A temporary file (named by :func:`atomic_output`) is stale when the process
    that wrote it no longer runs and it was not modified for :data:`STALE_AFTER`
    seconds; files of live writers (another process writing into the same folder)
    are left alone. Errors (a read-only folder) are ignored.
    """
    removed: list[Path] = []
    now = time.time()
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        m = _TMP.match(entry.name)
        if m is None or _alive(int(m.group(1))):
            continue
        try:
            if now - entry.stat(follow_symlinks=False).st_mtime < STALE_AFTER:
                continue
            os.unlink(entry.path)
            removed.append(Path(entry.path))
        except OSError:
            continue
    return removed


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, OSError):
        return True  # another user's process, or cannot tell: keep its file
    return True


def write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write a text file atomically."""
    p = Path(path)
    with atomic_output(p) as tmp:
        tmp.write_text(text)
    return p
