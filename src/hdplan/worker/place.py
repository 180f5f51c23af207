"""Where a worker listens, and which worker may serve a command (the standard library
only: the client runs this before anything heavy is imported).

A worker is named by a key: a hash of the Python executable and version, hdplan's own
files (path, size, modification time of every ``.py``), the location of the libraries
it loads, and the environment variables those libraries read when they load
(:data:`KEY_PREFIXES`, :data:`KEY_NAMES`). A command whose key differs (another
virtual environment, an edited source file, another ``MUJOCO_GL``) finds no worker and
runs in its own process.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import stat
import sys
from collections.abc import Mapping
from pathlib import Path

#: ``HDPLAN_WORKER=0`` (or off, no, false): run every command in its own process;
#: ``HDPLAN_WORKER=auto``: a command that finds no worker starts one in the background
#: for the commands after it (and runs in its own process meanwhile).
SWITCH = "HDPLAN_WORKER"
#: The folder of the workers' sockets (default: ``$XDG_RUNTIME_DIR/hdplan``, else
#: ``$TMPDIR/hdplan-worker-<uid>``); it must be the user's own, mode 0700.
DIR_VAR = "HDPLAN_WORKER_DIR"
#: Environment variables read when numpy, MuJoCo, numba, OpenGL and hdplan load: a
#: forked copy of the worker cannot take another value of them, so they name the worker.
KEY_PREFIXES = ("HDPLAN_", "MUJOCO_", "NUMBA_", "PYTHON", "LD_", "OMP_", "OPENBLAS_", "MKL_",
                "KMP_", "TBB_", "EGL_", "MESA_", "LIBGL_", "GALLIUM_", "__EGL", "__GLX",
                "PYOPENGL_", "LC_")  # fmt: skip
KEY_NAMES = ("LANG", "LANGUAGE", "HOME", "XDG_CACHE_HOME", "TMPDIR", "DISPLAY",
             "WAYLAND_DISPLAY")  # fmt: skip
#: Libraries the worker has loaded: where each is installed names the worker too.
LIBRARIES = ("numpy", "mujoco", "numba", "llvmlite", "scipy")
SOCKET_SUFFIX = ".sock"
_SOCKET_PATH_MAX = 107  # sockaddr_un.sun_path, less its closing NUL


class PlaceError(Exception):
    """The workers' folder cannot be used safely (the message says why and what to do)."""


def switched_off(env: Mapping[str, str] | None = None) -> bool:
    value = (os.environ if env is None else env).get(SWITCH, "").strip().lower()
    return value in ("0", "off", "no", "false")


def auto_start(env: Mapping[str, str] | None = None) -> bool:
    return (os.environ if env is None else env).get(SWITCH, "").strip().lower() == "auto"


def key_environment(env: Mapping[str, str]) -> dict[str, str]:
    """The variables of env that name a worker (all but :data:`SWITCH`)."""
    return {
        k: v
        for k, v in env.items()
        if (k.startswith(KEY_PREFIXES) or k in KEY_NAMES) and k not in (SWITCH, DIR_VAR)
    }


def _package_files(root: Path) -> list[str]:
    """Path, size and modification time of hdplan's ``.py`` files, in a fixed order."""
    rows = []
    for folder, dirs, files in os.walk(root):
        dirs[:] = sorted(d for d in dirs if d != "__pycache__")
        for name in sorted(files):
            if name.endswith(".py"):
                st = os.stat(os.path.join(folder, name))
                rows.append(f"{folder}/{name}:{st.st_size}:{st.st_mtime_ns}")
    return rows


def _library_places() -> list[str]:
    rows = []
    for name in LIBRARIES:
        spec = importlib.util.find_spec(name) if name not in sys.modules else None
        origin = getattr(sys.modules.get(name), "__file__", None) or (spec and spec.origin)
        if origin:
            st = os.stat(origin)
            rows.append(f"{name}:{origin}:{st.st_mtime_ns}")
        else:
            rows.append(f"{name}:-")
    return rows


def installation() -> list[str]:
    """What names a worker beside the environment: the interpreter, its version, flags,
    -X and -W options, hdplan's files and the libraries' places."""
    root = Path(__file__).resolve().parents[1]
    return [
        "hdplan-worker 1",
        sys.executable,
        sys.version,
        repr(sys.flags),
        repr(sorted(sys._xoptions.items())),
        repr(sys.warnoptions),  # -W
        *_package_files(root),
        *_library_places(),
    ]


def worker_key(env: Mapping[str, str] | None = None, installed: list[str] | None = None) -> str:
    """The key of the worker that may serve a command run with env (this process's
    environment by default); installed: :func:`installation`, when already known (the
    worker reads it once, at its start)."""
    env = os.environ if env is None else env
    parts = [
        *(installation() if installed is None else installed),
        *(f"{k}={v}" for k, v in sorted(key_environment(env).items())),
    ]
    return hashlib.sha256("\n".join(parts).encode("utf-8", "surrogateescape")).hexdigest()[:24]


def worker_dir(env: Mapping[str, str] | None = None) -> Path:
    """The workers' folder for this user (not created)."""
    env = os.environ if env is None else env
    named = env.get(DIR_VAR, "").strip()
    if named:
        return Path(os.path.abspath(named))  # the worker runs in another folder
    runtime = env.get("XDG_RUNTIME_DIR", "").strip()
    if runtime and _private_dir(Path(runtime)):
        return Path(os.path.abspath(runtime)) / "hdplan"
    tmp = env.get("TMPDIR", "").strip() or "/tmp"
    return Path(os.path.abspath(tmp)) / f"hdplan-worker-{os.getuid()}"


def _private_dir(path: Path) -> bool:
    try:
        st = os.lstat(path)
    except OSError:
        return False
    return stat.S_ISDIR(st.st_mode) and st.st_uid == os.getuid() and not st.st_mode & 0o077


def check_dir(path: Path, *, create: bool) -> Path:
    """path, made (mode 0700) when create and missing; PlaceError unless it is a folder
    (not a link) of this user that no one else may open."""
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        if not create:
            raise PlaceError(f"no workers' folder {path}") from None
        try:
            os.mkdir(path, 0o700)
        except FileExistsError:
            pass  # made meanwhile by another start: checked below like any folder
        except OSError as e:
            raise PlaceError(
                f"cannot make the workers' folder {path} ({e.strerror}); set {DIR_VAR} "
                "to a folder of yours"
            ) from None
        st = os.lstat(path)
    if not stat.S_ISDIR(st.st_mode):
        raise PlaceError(
            f"the workers' folder {path} is not a folder (or is a link); remove it or set "
            f"{DIR_VAR} to a folder of yours"
        )
    if st.st_uid != os.getuid():
        raise PlaceError(
            f"the workers' folder {path} belongs to user id {st.st_uid}, not to you; set "
            f"{DIR_VAR} to a folder of yours"
        )
    if st.st_mode & 0o077:
        # chmod is advised only for a folder of hdplan's naming: another one (/tmp, a
        # shared folder) is not the workers' to close.
        fix = (
            f"run 'chmod 700 {path}' or set {DIR_VAR} to another folder"
            if path.name.startswith("hdplan")
            else f"set {DIR_VAR} to a folder of yours that only you may open (mode 0700)"
        )
        raise PlaceError(
            f"the workers' folder {path} is open to other users (mode "
            f"{stat.S_IMODE(st.st_mode):04o}); {fix}"
        )
    return path


def socket_path(folder: Path, key: str) -> Path:
    """The socket of the worker with key in folder; PlaceError when the path is too long
    for a Unix socket."""
    path = folder / f"{key}{SOCKET_SUFFIX}"
    if len(os.fsencode(path)) > _SOCKET_PATH_MAX:
        raise PlaceError(
            f"the socket path {path} is longer than a Unix socket allows "
            f"({_SOCKET_PATH_MAX} bytes); set {DIR_VAR} to a shorter folder"
        )
    return path


def lock_path(folder: Path, key: str) -> Path:
    """Held (``flock``) by the one ``hdplan worker start`` that starts this worker."""
    return folder / f"{key}.lock"


def log_path(folder: Path, key: str) -> Path:
    """What the worker printed while it started (read when it fails to start)."""
    return folder / f"{key}.log"
