"""Files hdplan writes and reads: atomic outputs, checked paths, bounded reads.

Writing: :func:`atomic_output` writes to a temporary file in a private folder
beside the output (``.hdplan-tmp/``), then moves it into place with os.replace,
so a re-run that fails half-way never leaves a half-written file under the final
name. A run that is killed (kill -9) leaves its temporary file behind; the next
write into the same folder removes it (:func:`remove_stale_temporaries`). Only
files that hdplan made are ever removed: a temporary lives in ``.hdplan-tmp/``
and its name carries a checksum of itself (an ownership mark no user file
matches by chance); any other file, however it is named, is left alone.

Checking: :func:`check_output_file` refuses, before any work, an output that is
not a regular file or a new path (a folder, a FIFO, a device, a socket), one
under ``/dev``, ``/proc`` or ``/sys``, one whose folder is a file, and a name
longer than the file system allows.

Reading: :func:`read_regular` opens a file without blocking (a FIFO given as a
file never hangs) and refuses anything but a regular file, and anything larger
than the caller's limit.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import os
import re
import secrets
import stat
import time
from collections.abc import Iterator
from pathlib import Path

from hdplan.errors import InvalidOption

__all__ = [
    "TMP_DIR",
    "atomic_output",
    "check_output_file",
    "check_regular_input",
    "default_cache_dir",
    "file_kind",
    "read_regular",
    "remove_stale_temporaries",
    "write_text",
]

#: The private folder of temporary files, made beside an output and removed when empty.
TMP_DIR = ".hdplan-tmp"
# Temporary names: "<pid>-<8 hex>-<8 hex mark>.tmp<suffix>"; the mark is a checksum
# of "<pid>-<8 hex>" (see _mark), so that no user's file is taken for one of ours.
_TMP = re.compile(r"^(\d{1,10})-([0-9a-f]{8})-([0-9a-f]{8})\.tmp(\.[A-Za-z0-9]{1,16})?$")
# A temporary file untouched this long whose writer is gone is stale [s].
STALE_AFTER = 60.0
# Folders no output may go into: the kernel's, not files.
_SPECIAL_ROOTS = (Path("/dev"), Path("/proc"), Path("/sys"))


def _mark(pid: int, token: str) -> str:
    return hashlib.sha256(f"hdplan-temporary\0{pid}-{token}".encode()).hexdigest()[:8]


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path for ``path``; move it into place when the block ends.

    The temporary file is made in ``.hdplan-tmp/`` beside ``path`` (same file
    system, so the move is atomic), keeps ``path``'s suffix (writers pick the
    format from it), and has a short name whatever the length of ``path``'s. If
    the block raises, the temporary file is removed and nothing appears under
    ``path`` (an older file there is left untouched). The private folder is
    removed once empty.

    Args:
      path: The final file name; its folder is created if needed.
    """
    final = Path(path)
    folder = final.parent if str(final.parent) else Path(".")
    folder.mkdir(parents=True, exist_ok=True)
    tmp_dir = folder / TMP_DIR
    remove_stale_temporaries(folder)
    suffix = final.suffix if re.fullmatch(r"\.[A-Za-z0-9]{1,16}", final.suffix) else ""
    while True:
        token = secrets.token_hex(4)
        pid = os.getpid()
        tmp = tmp_dir / f"{pid}-{token}-{_mark(pid, token)}.tmp{suffix}"
        try:
            tmp_dir.mkdir(exist_ok=True)
            # Mode 0o666 less the umask, like any new file (mkstemp would make it 0o600).
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
            break
        except FileExistsError:
            if not tmp_dir.is_dir():
                raise InvalidOption(
                    f"cannot write {final}: {tmp_dir} is a file; hdplan needs that name "
                    "for its temporary files (move the file away)"
                ) from None
            continue
        except FileNotFoundError:  # another writer removed the empty folder meanwhile
            continue
    try:
        yield tmp
        os.replace(tmp, final)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise
    finally:
        with contextlib.suppress(OSError):
            tmp_dir.rmdir()  # only when empty: other writers' files stay


def remove_stale_temporaries(folder: str | os.PathLike[str]) -> list[Path]:
    """Remove the temporary files of killed writers beside ``folder``'s outputs.

    Looks only in ``folder/.hdplan-tmp/``, at regular files named and marked by
    :func:`atomic_output`: such a file is stale when the process that wrote it no
    longer runs and it was not modified for :data:`STALE_AFTER` seconds; files of
    live writers (another process writing into the same folder) are left alone,
    and so is every other file. Errors (a read-only folder) are ignored.
    """
    removed: list[Path] = []
    now = time.time()
    tmp_dir = Path(folder) / TMP_DIR
    try:
        if not stat.S_ISDIR(os.lstat(tmp_dir).st_mode):
            return removed
        entries = list(os.scandir(tmp_dir))
    except OSError:
        return removed
    for entry in entries:
        m = _TMP.match(entry.name)
        if m is None or m.group(3) != _mark(int(m.group(1)), m.group(2)):
            continue
        if _alive(int(m.group(1))):
            continue
        try:
            st = entry.stat(follow_symlinks=False)
            if not stat.S_ISREG(st.st_mode) or now - st.st_mtime < STALE_AFTER:
                continue
            os.unlink(entry.path)
            removed.append(Path(entry.path))
        except OSError:
            continue
    with contextlib.suppress(OSError):
        tmp_dir.rmdir()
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


# -- what a path is ---------------------------------------------------------------------


def file_kind(mode: int) -> str:
    """What a file of this ``st_mode`` is, in words ("a FIFO", "a folder", ...)."""
    for test, name in (
        (stat.S_ISREG, "a regular file"),
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
        (stat.S_ISLNK, "a symbolic link"),
    ):
        if test(mode):
            return name
    return "a special file"


def _under_special_root(path: Path) -> Path | None:
    try:
        real = Path(os.path.realpath(path))
    except (OSError, ValueError):
        return None
    for root in _SPECIAL_ROOTS:
        for p in (path.absolute(), real):
            if p == root or root in p.parents:
                return root
    return None


def _name_max(folder: Path) -> int:
    try:
        return int(os.pathconf(folder, "PC_NAME_MAX"))
    except (OSError, ValueError):
        return 255


def check_output_file(path: str | os.PathLike[str], flag: str) -> None:
    """Refuse an output that hdplan must not write, before any work.

    An output must be a new path or a regular file (which is replaced
    atomically), outside ``/dev``, ``/proc`` and ``/sys``, in a folder that is a
    folder (or can be made), with names the file system accepts.

    Args:
      path: The output file.
      flag: The option that named it, for the message (``--json``).

    Raises:
      InvalidOption: Any of the above does not hold.
    """
    p = Path(path)
    shown = str(p)
    if not shown or shown in (".", "..") or shown.endswith(os.sep):
        raise InvalidOption(f"{flag} {shown!r} is a folder name; give a file name")
    root = _under_special_root(p)
    if root is not None:
        raise InvalidOption(
            f"{flag} {shown!r} is under {root}, which holds devices and kernel files, not "
            "outputs: give a file in a folder of yours"
        )
    try:
        st = os.stat(p)
    except FileNotFoundError:
        st = None
    except NotADirectoryError:
        st = None  # a parent is a file: said below
    except OSError as e:
        if e.errno == errno.ENAMETOOLONG:
            st = None  # said below
        else:
            raise InvalidOption(f"{flag} {shown!r} cannot be checked: {e.strerror}") from None
    if st is not None:
        if stat.S_ISDIR(st.st_mode):
            raise InvalidOption(f"{flag} {shown!r} is a folder; give a file name")
        if not stat.S_ISREG(st.st_mode):
            raise InvalidOption(
                f"{flag} {shown!r} is {file_kind(st.st_mode)}, not a regular file: hdplan "
                "never writes over special files; give a new file name"
            )
        return
    # A new file: the nearest existing ancestor must be a folder, names must fit.
    parts = p.absolute().parts
    existing = Path(parts[0])
    for i in range(1, len(parts)):
        nxt = existing / parts[i]
        try:
            st_n = os.stat(nxt)
        except (FileNotFoundError, NotADirectoryError):
            break
        except OSError as e:
            if e.errno == errno.ENAMETOOLONG:
                break
            raise InvalidOption(f"{flag} {shown!r} cannot be checked: {e.strerror}") from None
        if not stat.S_ISDIR(st_n.st_mode) and i < len(parts) - 1:
            raise InvalidOption(
                f"{flag} {shown!r}: {str(nxt)!r} is {file_kind(st_n.st_mode)}, not a folder; "
                "give a path whose folders are folders"
            )
        existing = nxt
    limit = _name_max(existing)
    for name in p.parts:
        if len(os.fsencode(name)) > limit:
            raise InvalidOption(
                f"{flag}: the name {name[:40]!r}... is {len(os.fsencode(name))} bytes long, "
                f"more than the {limit} this file system allows; give a shorter name"
            )


# -- reading ------------------------------------------------------------------------------


def read_regular(path: str | os.PathLike[str], *, max_bytes: int, what: str) -> bytes:
    """A regular file's bytes, read without blocking and at most ``max_bytes``.

    The file is opened non-blocking and checked on the open descriptor, so a FIFO
    or a device given as a file is refused, never read (never waited on).

    Args:
      path: The file.
      max_bytes: The largest size accepted.
      what: What the file is, for the messages ("result file", "scene file").

    Raises:
      InvalidOption: Missing, not a regular file, or larger than ``max_bytes``.
    """
    p = Path(path)
    try:
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise InvalidOption(f"{what} not found: {p}") from None
    except IsADirectoryError:
        raise InvalidOption(f"{what} {str(p)!r} is a folder; give a file") from None
    except OSError as e:
        raise InvalidOption(f"{what} {str(p)!r} cannot be read: {e.strerror}") from None
    with os.fdopen(fd, "rb") as f:
        st = os.fstat(f.fileno())
        if not stat.S_ISREG(st.st_mode):
            raise InvalidOption(
                f"{what} {str(p)!r} is {file_kind(st.st_mode)}, not a regular file; give a file"
            )
        if st.st_size > max_bytes:
            raise InvalidOption(
                f"{what} {str(p)!r} is {_mib(st.st_size)}, more than the {_mib(max_bytes)} "
                f"hdplan reads from a {what}"
            )
        data = f.read(max_bytes + 1)
    if len(data) > max_bytes:  # grew while read
        raise InvalidOption(
            f"{what} {str(p)!r} is larger than the {_mib(max_bytes)} hdplan reads from a {what}"
        )
    return data


def check_regular_input(
    path: str | os.PathLike[str], what: str, error: type[Exception] = InvalidOption
) -> None:
    """Raise ``error`` unless ``path`` is a regular file (or a link to one).

    The messages tell the cases apart: "<what> not found: PATH", or "<what>
    'PATH' is a FIFO (named pipe), not a regular file" (a folder, a device...).
    """
    try:
        st = os.stat(path)
    except (FileNotFoundError, NotADirectoryError):
        raise error(f"{what} not found: {path}") from None
    except OSError as e:
        raise error(f"{what} {str(path)!r} cannot be read: {e.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        raise error(
            f"{what} {str(path)!r} is {file_kind(st.st_mode)}, not a regular file; give a file"
        )


def regular_file_or_none(path: str | os.PathLike[str]) -> str | None:
    """None when ``path`` is a regular file (or missing); else what it is, in words."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return None if stat.S_ISREG(st.st_mode) else file_kind(st.st_mode)


def default_cache_dir() -> Path:
    """``$HDPLAN_CACHE`` if set, else ``~/.cache/hdplan``."""
    env = os.environ.get("HDPLAN_CACHE")
    return Path(env).expanduser() if env else Path.home() / ".cache" / "hdplan"


def _mib(n: int) -> str:
    return f"{n / 2**20:,.1f} MiB" if n >= 2**20 else f"{n:,} bytes"
