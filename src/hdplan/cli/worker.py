"""``hdplan worker start | stop | status``: the warm worker of :mod:`hdplan.worker`.

``start`` launches the worker in its own session and returns once it listens (a first
run after install compiles the kernels first); every ``hdplan`` command run from a
shell with the same Python, hdplan files and environment is then served by it, until
``stop``, the idle timeout, or ``HDPLAN_WORKER=0``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import select
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from hdplan.cli.common import float_arg
from hdplan.errors import InvalidOption
from hdplan.worker import place, wire
from hdplan.worker.client import connect

MAX_IDLE_MIN = 7 * 24 * 60.0  # a week
START_TIMEOUT_S = 600.0  # a first run compiles the kernels (7-10 s here) before it listens


def add_worker_parser(sub: Any) -> argparse.ArgumentParser:
    worker = sub.add_parser(
        "worker",
        help="start, stop or show the warm worker that serves later commands",
        description="A warm worker loads the libraries and kernels once; every later "
        "hdplan command run from a shell with the same Python, hdplan files and "
        "environment is forked from it and answers at once (the user guide's 'A warm "
        "worker'). HDPLAN_WORKER=0 runs a command in its own process; HDPLAN_WORKER=auto "
        "starts a worker when none runs.",
    )
    actions = worker.add_subparsers(dest="action", metavar="ACTION", required=True)
    start = actions.add_parser(
        "start", help="start a worker for this Python, hdplan and environment (or say it runs)"
    )
    start.add_argument(
        "--idle-timeout", type=float_arg, default=30.0, metavar="MIN",
        help="stop after this many minutes without a command (default 30)",
    )  # fmt: skip
    start.set_defaults(run=cmd_start)
    stop = actions.add_parser("stop", help="stop this environment's worker")
    stop.add_argument(
        "--all", action="store_true", help="stop every worker of yours (other environments too)"
    )
    stop.set_defaults(run=cmd_stop)
    status = actions.add_parser(
        "status", help="say whether a worker serves this environment (exit 1 if none)"
    )
    status.add_argument("--json", action="store_true", help="print the worker's state as JSON")
    status.set_defaults(run=cmd_status)
    for sp in (start, stop, status):
        sp.add_argument(
            "--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks"
        )
    return worker


def _folder(*, create: bool) -> Path:
    try:
        return place.check_dir(place.worker_dir(), create=create)
    except place.PlaceError as e:
        raise InvalidOption(str(e)) from None


def _ask(sock: socket.socket | None, message: dict[str, Any]) -> dict[str, Any] | None:
    """The answer of the worker connected on sock to message, or None (none answered)."""
    if sock is None:
        return None
    with sock:
        try:
            sock.settimeout(10.0)
            wire.send(sock, message)
            return wire.receive(sock)
        except (OSError, wire.WireError):
            return None


def _connect_to(sock_path: Path) -> socket.socket | None:
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        sock.settimeout(10.0)
        sock.connect(os.fsdecode(sock_path))
    except OSError:
        sock.close()
        return None
    return sock


def ping(sock_path: Path | None = None) -> dict[str, Any] | None:
    """The worker's state (this environment's, or the one at sock_path), or None."""
    sock = connect() if sock_path is None else _connect_to(sock_path)
    worker = (_ask(sock, {"op": "ping"}) or {}).get("worker")
    return worker if isinstance(worker, dict) else None


def cmd_start(args: argparse.Namespace) -> int:
    """``hdplan worker start``."""
    if not 0 < args.idle_timeout <= MAX_IDLE_MIN:  # (nan and inf too)
        raise InvalidOption(
            f"--idle-timeout must be > 0 and <= {MAX_IDLE_MIN:g} minutes, got {args.idle_timeout:g}"
        )
    if place.switched_off():
        raise InvalidOption(
            f"{place.SWITCH}={os.environ[place.SWITCH]!r} turns the worker off; unset it to "
            "start one"
        )
    key = place.worker_key()
    try:
        path = place.socket_path(place.worker_dir(), key)  # before the folder is made
    except place.PlaceError as e:
        raise InvalidOption(str(e)) from None
    folder = _folder(create=True)
    with _start_lock(folder, key):  # one start at a time; the others find it running
        running = ping()
        if running is not None:
            print(f"hdplan worker: already running (pid {running['pid']}, {path})")
            return 0
        return _start(args, folder, key)


@contextlib.contextmanager
def _start_lock(folder: Path, key: str) -> Iterator[None]:
    import fcntl

    fd = os.open(place.lock_path(folder, key), os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o600)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)  # released when this process ends, however it ends
        yield
    finally:
        os.close(fd)


def _start(args: argparse.Namespace, folder: Path, key: str) -> int:
    print("hdplan worker: starting (loading the libraries and kernels; a first run after "
          "install compiles them)", file=sys.stderr, flush=True)  # fmt: skip
    read_fd, write_fd = os.pipe()
    log = place.log_path(folder, key)
    with open(log, "w", encoding="utf-8", opener=_private_opener) as err:
        proc = subprocess.Popen(
            [sys.executable, *subprocess._args_from_interpreter_flags(),  # type: ignore[attr-defined]
             "-m", "hdplan.worker.server",
             "--idle-timeout", repr(args.idle_timeout * 60.0), "--ready-fd", str(write_fd)],
            cwd=folder, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=err,
            pass_fds=(write_fd,), start_new_session=True,
            env={**os.environ, place.DIR_VAR: str(folder)},  # absolute: it runs in folder
        )  # fmt: skip
    os.close(write_fd)
    message = _read_ready(read_fd, proc)
    if "ready" in message:
        if message["ready"] != key:
            _stop_at(Path(message["socket"]))
            raise InvalidOption(
                "the worker loads another hdplan or environment than this command "
                "(run 'hdplan worker start' from the environment that runs the commands)"
            )
        print(f"hdplan worker: ready (pid {message['pid']}, {message['socket']}; stops "
              f"after {args.idle_timeout:g} min without a command)")  # fmt: skip
        return 0
    why = message.get("error") or _last_line(log) or f"exit status {proc.poll()}"
    raise InvalidOption(f"the worker did not start: {why} (its log: {log})")


def _private_opener(path: str, flags: int) -> int:
    return os.open(path, flags | os.O_NOFOLLOW, 0o600)


def _read_ready(fd: int, proc: subprocess.Popen[bytes]) -> dict[str, Any]:
    data = b""
    deadline = time.monotonic() + START_TIMEOUT_S
    try:
        while time.monotonic() < deadline:
            ready, _, _ = select.select([fd], [], [], 1.0)
            if not ready:
                if proc.poll() is not None:
                    break
                continue
            chunk = os.read(fd, 4096)
            if not chunk:
                break
            data += chunk
    finally:
        os.close(fd)
    line = data.decode("utf-8", "replace").strip().splitlines()
    try:
        message = json.loads(line[0]) if line else {}
    except ValueError:
        message = {}
    if not message and proc.poll() is None:
        proc.terminate()
        message = {"error": f"not ready after {START_TIMEOUT_S:g} s"}
    return message if isinstance(message, dict) else {}


def _last_line(path: Path) -> str:
    with contextlib.suppress(OSError):
        lines = [ln.strip() for ln in path.read_text(errors="replace").splitlines() if ln.strip()]
        return lines[-1] if lines else ""
    return ""


def _stop_at(sock_path: Path) -> dict[str, Any] | None:
    """Tell the worker at sock_path to stop; its answer, or None if none answered."""
    return _ask(_connect_to(sock_path), {"op": "stop"})


def cmd_stop(args: argparse.Namespace) -> int:
    """``hdplan worker stop``: the worker takes no new command; it exits once its running
    commands end."""
    try:
        folder = place.check_dir(place.worker_dir(), create=False)
    except place.PlaceError:
        print("hdplan worker: none running")
        return 0
    if args.all:
        socks = sorted(folder.glob(f"*{place.SOCKET_SUFFIX}"))
    else:
        socks = [place.socket_path(folder, place.worker_key())]
    stopped = 0
    for s in socks:
        answer = _stop_at(s)
        if answer is None:
            continue
        stopped += 1
        _wait_gone(s)
        running = int(answer.get("running", 0))
        after = f"; it exits when its {running} running command(s) end" if running else ""
        print(f"hdplan worker: stopped ({s}{after})")
    if not stopped:
        print("hdplan worker: none running")
    return 0


def _wait_gone(sock_path: Path, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and os.path.lexists(sock_path):
        time.sleep(0.05)


def cmd_status(args: argparse.Namespace) -> int:
    """``hdplan worker status``: exit 0 when a worker serves this environment, else 1."""
    state = ping()
    others = [w for w in _other_workers() if state is None or w["pid"] != state["pid"]]
    if args.json:
        print(json.dumps({"worker": state, "others": others}, indent=2))
    elif state is None:
        print("hdplan worker: none serves this environment (hdplan worker start)")
    else:
        up = time.time() - float(state["started"])
        print(f"hdplan worker: running, pid {state['pid']}, {state['socket']}\n"
              f"  up {up:.0f} s, {state['served']} commands served, "
              f"{len(state['running'])} running, idle timeout "
              f"{float(state['idle_timeout_s']) / 60:g} min")  # fmt: skip
    if others and not args.json:
        pids = ", ".join(str(w["pid"]) for w in others)
        print(f"  {len(others)} other worker(s) of yours serve another Python, hdplan files or "
              f"environment (pid {pids}); 'hdplan worker stop --all' stops them")  # fmt: skip
    return 0 if state is not None else 1


def _other_workers() -> list[dict[str, Any]]:
    """The state of every worker in the workers' folder that answers."""
    try:
        folder = place.check_dir(place.worker_dir(), create=False)
    except place.PlaceError:
        return []
    found = (ping(s) for s in sorted(folder.glob(f"*{place.SOCKET_SUFFIX}")))
    return [w for w in found if w is not None]
