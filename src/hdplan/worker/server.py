"""The warm worker: load once, then fork a copy of this process for each command.

Started by ``hdplan worker start`` (:mod:`hdplan.cli.worker`) as
``python -m hdplan.worker.server``. It imports the command line, runs the commands of
:data:`WARM_UP` once (numba's kernels loaded, the default scene's model cached), then
listens on its socket (:mod:`hdplan.worker.place`). For each run request it forks: the
child takes the client's standard streams, working folder, environment, umask and
arguments, runs :func:`hdplan.cli.command.main` and exits with its status; the worker
passes signals from the client to the child, sends the child's wait status back, and
stops the child when the client goes away (SIGTERM, as a closed terminal would).

The worker forks only while it has a single thread (numba's threading layer not
started, no thread of its own): its main loop is one ``selectors`` loop.
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import io
import json
import os
import selectors
import signal
import socket
import stat
import struct
import sys
import threading
import time
import traceback
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hdplan.worker import place, wire
from hdplan.worker.client import FORWARDED

#: What the worker runs once before it listens (their output is discarded): the default
#: plan loads the kernels of HD-I, the centre checker and the between-cells check.
WARM_UP: tuple[tuple[str, ...], ...] = (("plan",),)
DEFAULT_IDLE_S = 30 * 60.0
REQUEST_TIMEOUT_S = 10.0  # for a request to arrive once connected
MAX_WAIT_S = 3600.0  # the longest select() (an idle timeout may be longer)


@dataclass
class _Job:
    pid: int
    conn: socket.socket
    argv: list[str]
    reader: wire.Reader = field(default_factory=wire.Reader)  # the client's signals


@dataclass
class _Pending:
    """A connection whose request is still arriving (read as it comes, never waited on)."""

    conn: socket.socket
    reader: wire.Reader
    deadline: float


@dataclass
class _State:
    key: str
    installed: list[str]  # place.installation() at the start: what the key was made of
    path: Path
    idle_timeout: float
    started: float = field(default_factory=time.time)
    served: int = 0
    last: float = field(default_factory=time.monotonic)
    stopping: bool = False
    jobs: dict[int, _Job] = field(default_factory=dict)
    pending: dict[socket.socket, _Pending] = field(default_factory=dict)
    inode: int = -1  # the socket file's, to remove it only while it is this worker's

    def describe(self) -> dict[str, Any]:
        import hdplan

        return {
            "pid": os.getpid(),
            "key": self.key,
            "socket": str(self.path),
            "started": self.started,
            "idle_timeout_s": self.idle_timeout,
            "served": self.served,
            "running": [job.argv for job in self.jobs.values()],
            "python": sys.executable,
            "hdplan": hdplan.__version__,
        }


def warm_up() -> None:
    """Load what the commands use: the command line and the :data:`WARM_UP` runs."""
    from hdplan.cli import command

    for argv in WARM_UP:
        sink = io.StringIO()
        with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
            command.main(list(argv))


def single_threaded() -> str | None:
    """Why forking this process would be unsafe now, or None."""
    if threading.active_count() != 1:
        return f"{threading.active_count()} Python threads are running"
    parallel = sys.modules.get("numba.np.ufunc.parallel")
    if parallel is not None and getattr(parallel, "_is_initialized", False):
        return "numba's threading layer has started"
    return None


def bind(path: Path) -> socket.socket:
    """The listening socket at path (mode 0600). A socket already there is taken over
    only when no worker answers on it (one that was killed); any other file is refused."""
    with contextlib.suppress(FileNotFoundError):
        st = os.lstat(path)
        if not stat.S_ISSOCK(st.st_mode):
            raise place.PlaceError(f"{path} exists and is not a worker's socket; remove it")
        probe = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        probe.settimeout(5.0)  # a live worker with a full backlog: busy, not dead
        try:
            probe.connect(os.fsdecode(path))
        except ConnectionRefusedError:
            os.unlink(path)  # a killed worker's socket: nobody listens on it
        else:
            raise place.PlaceError(f"a worker already listens on {path}")
        finally:
            probe.close()
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    old = os.umask(0o177)
    try:
        sock.bind(os.fsdecode(path))
    finally:
        os.umask(old)
    sock.listen(64)
    return sock


def retire(listener: socket.socket, state: _State) -> None:
    """Close the listening socket and remove its file (if still this worker's)."""
    listener.close()
    with contextlib.suppress(OSError):
        if os.lstat(state.path).st_ino == state.inode:  # not a later worker's
            os.unlink(state.path)


def peer_uid(conn: socket.socket) -> int:
    creds = conn.getsockopt(socket.SOL_SOCKET, socket.SO_PEERCRED, struct.calcsize("3i"))
    return int(struct.unpack("3i", creds)[1])


def serve(listener: socket.socket, state: _State) -> None:
    """The main loop, until stopped, idle for state.idle_timeout, or signalled."""
    wake_r, wake_w = os.pipe()
    os.set_blocking(wake_r, False)
    os.set_blocking(wake_w, False)
    old_wakeup = signal.set_wakeup_fd(wake_w)

    def stop(signum: int, frame: object) -> None:
        state.stopping = True

    handlers = {s: signal.signal(s, stop) for s in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP)}
    handlers[signal.SIGCHLD] = signal.signal(signal.SIGCHLD, lambda s, f: None)
    selector = selectors.DefaultSelector()
    selector.register(listener, selectors.EVENT_READ, "listen")
    selector.register(wake_r, selectors.EVENT_READ, "wake")
    context = _Context(listener, selector, (wake_r, wake_w))
    try:
        while True:
            _reap(state, selector)
            if state.stopping:
                # No new command: the socket goes at once (a client then runs its command
                # in its own process); the running ones end first.
                with contextlib.suppress(KeyError, ValueError):
                    selector.unregister(listener)
                retire(listener, state)
                if not state.jobs:
                    return
            now = time.monotonic()
            for pending in [p for p in state.pending.values() if p.deadline <= now]:
                _drop(pending, state, selector)  # connected, and silent for too long
            timeout = MAX_WAIT_S
            if not state.jobs and not state.pending:
                idle = state.idle_timeout - (now - state.last)
                if idle <= 0:
                    return
                timeout = min(timeout, idle)
            if state.pending:
                timeout = min(timeout, *(p.deadline - now for p in state.pending.values()))
            for key, _ in selector.select(max(timeout, 0.0)):
                if key.data == "listen":
                    _accept(listener, state, selector)
                elif key.data == "wake":
                    with contextlib.suppress(BlockingIOError):
                        while os.read(wake_r, 512):
                            pass
                elif isinstance(key.data, _Pending):
                    _read_request(key.data, state, selector, context)
                else:
                    _from_client(key.data, state, selector)
    finally:
        selector.close()
        signal.set_wakeup_fd(old_wakeup)
        for s, h in handlers.items():
            signal.signal(s, h)
        os.close(wake_r)
        os.close(wake_w)


@dataclass
class _Context:
    """What a forked child closes: the worker's own descriptors."""

    listener: socket.socket
    selector: selectors.BaseSelector
    pipe: tuple[int, int]


def _reap(state: _State, selector: selectors.BaseSelector) -> None:
    while state.jobs:
        try:
            pid, status = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            return
        job = state.jobs.pop(pid, None)
        if job is None:
            continue
        with contextlib.suppress(KeyError, ValueError):
            selector.unregister(job.conn)
        with contextlib.suppress(OSError):
            job.conn.settimeout(1.0)  # a few bytes into an empty buffer: at once
            wire.send(job.conn, {"status": status})
        job.conn.close()
        state.last = time.monotonic()


def _from_client(job: _Job, state: _State, selector: selectors.BaseSelector) -> None:
    """A running command's client sent a signal to pass on, or went away."""
    if job.pid not in state.jobs:
        return
    try:
        job.reader.feed(job.conn)
    except wire.WireError:
        selector.unregister(job.conn)
        with contextlib.suppress(ProcessLookupError):
            os.kill(job.pid, signal.SIGTERM)  # nobody waits for it: end it
        return
    while job.reader.messages:  # (a Ctrl-C and a kill may come in one read)
        signum = job.reader.messages.pop(0).get("signal")
        if isinstance(signum, int) and signum in FORWARDED:
            with contextlib.suppress(ProcessLookupError):
                os.kill(job.pid, signum)


def _accept(listener: socket.socket, state: _State, selector: selectors.BaseSelector) -> None:
    try:
        conn, _ = listener.accept()
    except OSError:
        return
    try:
        if peer_uid(conn) != os.getuid():
            conn.settimeout(1.0)
            wire.send(conn, {"refused": "another user's process"})
            conn.close()
            return
        conn.setblocking(False)
    except OSError:
        conn.close()
        return
    pending = _Pending(conn, wire.Reader(with_fds=True), time.monotonic() + REQUEST_TIMEOUT_S)
    state.pending[conn] = pending
    selector.register(conn, selectors.EVENT_READ, pending)


def _drop(pending: _Pending, state: _State, selector: selectors.BaseSelector) -> None:
    state.pending.pop(pending.conn, None)
    with contextlib.suppress(KeyError, ValueError):
        selector.unregister(pending.conn)
    pending.reader.close()
    pending.conn.close()


def _read_request(
    pending: _Pending, state: _State, selector: selectors.BaseSelector, context: _Context
) -> None:
    try:
        pending.reader.feed(pending.conn)
    except wire.WireError:
        _drop(pending, state, selector)
        return
    if not pending.reader.messages:
        return
    request = pending.reader.messages[0]  # one request a connection
    conn, fds = pending.conn, pending.reader.fds
    state.pending.pop(conn, None)
    selector.unregister(conn)
    try:
        conn.settimeout(REQUEST_TIMEOUT_S)  # for the answers below
    except OSError:
        pending.reader.close()
        conn.close()
        return
    state.last = time.monotonic()
    op = request.get("op")
    if op == "ping":
        with contextlib.suppress(OSError):
            wire.send(conn, {"worker": state.describe()})
        conn.close()
    elif op == "stop":
        state.stopping = True
        with contextlib.suppress(OSError):
            wire.send(conn, {"stopping": True, "running": len(state.jobs)})
        conn.close()
    elif op == "run" and not state.stopping:
        _fork(conn, request, fds, state, selector, context)
    else:
        with contextlib.suppress(OSError):
            wire.send(conn, {"refused": "stopping" if state.stopping else f"unknown op {op!r}"})
        conn.close()
    pending.reader.close()  # the worker's copies (the child has its own)


def _fork(
    conn: socket.socket,
    request: dict[str, Any],
    fds: list[int],
    state: _State,
    selector: selectors.BaseSelector,
    context: _Context,
) -> None:
    why = single_threaded() or _bad_request(request, fds, state.key, state.installed)
    if why is not None:
        with contextlib.suppress(OSError):
            wire.send(conn, {"refused": why})
        conn.close()
        return
    sys.stdout.flush()
    sys.stderr.flush()
    parent = os.getpid()
    # The signals a client passes on stay blocked from the fork until the child has its
    # own handlers (a Ctrl-C in between would meet the worker's handler and be lost).
    held = {*FORWARDED, signal.SIGTERM, signal.SIGHUP}
    signal.pthread_sigmask(signal.SIG_BLOCK, held)
    pid = os.fork()
    if pid == 0:  # the command's process: never returns
        code = 1
        try:
            _close_worker(context, state, conn)
            _end_with_parent(parent)
            code = _child(request, fds, held)
        finally:
            os._exit(code)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, held)
    state.jobs[pid] = _Job(pid, conn, list(request["argv"]))
    state.served += 1
    try:
        wire.send(conn, {"pid": pid})
        conn.setblocking(False)
    except OSError:
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGTERM)
    selector.register(conn, selectors.EVENT_READ, state.jobs[pid])


def _bad_request(
    request: dict[str, Any], fds: list[int], key: str, installed: list[str]
) -> str | None:
    env, streams, ignored = request.get("env"), request.get("streams"), request.get("ignored")
    ok = (
        isinstance(request.get("argv"), list)
        and all(isinstance(a, str) for a in request["argv"])
        and isinstance(request.get("cwd"), str)
        and isinstance(env, dict)
        and all(isinstance(k, str) and isinstance(v, str) for k, v in env.items())
        and isinstance(request.get("umask"), int)
        and isinstance(streams, list)
        and all(s in (0, 1, 2) for s in streams)
        and len(set(streams)) == len(streams)
        and len(fds) == len(streams) + 1  # the streams, then the working folder
        and isinstance(ignored, list)
        and all(isinstance(s, int) and s in {int(f) for f in FORWARDED} for s in ignored)
        and isinstance(request.get("unbuffered"), bool)
        and isinstance(request.get("path0"), str)
    )
    if not ok:
        return "a malformed request"
    if place.worker_key(env, installed) != key:
        return "another environment"  # the client's variables name another worker
    return None


def _end_with_parent(parent: int) -> None:
    """In the child (Linux): SIGTERM when the worker dies, so that no command outlives
    the worker that answers for it (its client then says the worker stopped)."""
    import ctypes

    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGTERM))  # PR_SET_PDEATHSIG
    if os.getppid() != parent:  # it died before prctl took hold
        os.kill(os.getpid(), signal.SIGTERM)


def _close_worker(context: _Context, state: _State, conn: socket.socket) -> None:
    """In the child: let go of the worker's socket, loop and other clients."""
    signal.set_wakeup_fd(-1)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    for s in (signal.SIGTERM, signal.SIGHUP, signal.SIGCHLD, signal.SIGQUIT):
        signal.signal(s, signal.SIG_DFL)
    context.selector.close()
    context.listener.close()
    for fd in context.pipe:
        os.close(fd)
    for job in state.jobs.values():
        job.conn.close()
    for pending in state.pending.values():
        pending.reader.close()
        pending.conn.close()
    conn.close()


def _child(request: dict[str, Any], fds: list[int], held: set[signal.Signals]) -> int:
    """Run the request's command as its own process would (in the forked child), the
    held signals unblocked once it can answer them as the command does."""
    *stream_fds, here = fds
    for target in (0, 1, 2):
        if target in request["streams"]:
            os.dup2(stream_fds[request["streams"].index(target)], target)
        else:
            with contextlib.suppress(OSError):
                os.close(target)
    for fd in stream_fds:
        if fd > 2:
            os.close(fd)
    _reopen_streams(unbuffered=request["unbuffered"])
    os.environ.clear()
    os.environ.update(request["env"])
    os.umask(request["umask"])
    sys.argv = [request.get("argv0") or "hdplan", *request["argv"]]
    if sys.path:
        sys.path[0] = request["path0"]  # the script's folder, or -m's working folder
    try:
        os.fchdir(here)  # the client's folder itself, whatever its path is now
    except OSError as e:
        sys.stderr.write(f"hdplan: error: cannot enter the working folder {request['cwd']}: "
                         f"{e.strerror}\n")  # fmt: skip
        return 2
    finally:
        os.close(here)
    for signum in request["ignored"]:  # as the client had them (nohup, a script's '&')
        signal.signal(signum, signal.SIG_IGN)
    code: int = 1
    try:
        from hdplan.cli import command

        signal.pthread_sigmask(signal.SIG_UNBLOCK, held)
        code = command.main(request["argv"])
    except KeyboardInterrupt:  # before the command's own handler was reached
        sys.stderr.write("hdplan: interrupted\n")
        code = 130
    except SystemExit as e:
        code = _exit_code(e.code)
    except BaseException:
        traceback.print_exc()
        code = 1
    return _finish(code)


def _finish(code: int) -> int:
    """What Python does as a process ends: wait for its threads, run the exit functions,
    flush stdout (a failure is printed as an ignored exception, and the status becomes
    120) and stderr."""
    shutdown = getattr(threading, "_shutdown", None)
    if shutdown is not None:
        with contextlib.suppress(Exception):
            shutdown()
    with contextlib.suppress(Exception):
        atexit._run_exitfuncs()
    failed = False
    out, err = sys.stdout, sys.stderr
    if out is not None and not out.closed:
        try:
            out.flush()
        except Exception as e:
            failed = True
            if err is not None:
                with contextlib.suppress(Exception):
                    err.write(f"Exception ignored in: {out!r}\n")
                    err.write("".join(traceback.format_exception_only(type(e), e)))
    if err is not None and not err.closed:
        try:
            err.flush()
        except Exception:
            failed = True
    return 120 if failed else code


def _exit_code(value: object) -> int:
    if value is None:
        return 0
    if isinstance(value, int):
        return value & 0xFF
    sys.stderr.write(f"{value}\n")
    return 1


def _reopen_streams(*, unbuffered: bool) -> None:
    """sys.stdin, stdout and stderr on descriptors 0, 1 and 2 (now the client's), made as
    Python makes a process's own (``create_stdio``): named ``<stdout>``..., newlines
    untranslated, line-buffered on a terminal and for stderr, written through with
    ``-u`` or PYTHONUNBUFFERED."""
    encoding, errors = sys.__stdout__.encoding, sys.__stdout__.errors  # type: ignore[union-attr]
    for fd, name in ((0, "stdin"), (1, "stdout"), (2, "stderr")):
        try:
            os.fstat(fd)
        except OSError:
            setattr(sys, name, None)
            continue
        raw = io.FileIO(fd, "r" if fd == 0 else "w", closefd=False)
        raw.name = f"<{name}>"
        buffer: Any = raw
        if fd == 0:
            buffer = io.BufferedReader(raw)
        elif not unbuffered:
            buffer = io.BufferedWriter(raw)
        stream = io.TextIOWrapper(
            buffer,
            encoding=encoding,
            errors="backslashreplace" if fd == 2 else errors,
            newline="\n",
            line_buffering=not unbuffered and (raw.isatty() or fd == 2),
            write_through=unbuffered,
        )
        setattr(sys, name, stream)


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m hdplan.worker.server")
    p.add_argument("--idle-timeout", type=float, default=DEFAULT_IDLE_S)
    p.add_argument("--ready-fd", type=int, default=None)
    p.add_argument("--no-warm-up", action="store_true")
    args = p.parse_args(argv)
    ready = os.fdopen(args.ready_fd, "w") if args.ready_fd is not None else None

    def say(message: dict[str, Any]) -> None:
        if ready is not None:
            ready.write(json.dumps(message) + "\n")
            ready.flush()

    try:
        # The key of the environment the worker was started in, before the back end's
        # choice below sets MUJOCO_GL in it.
        installed = place.installation()
        key = place.worker_key(installed=installed)
        folder = place.check_dir(place.worker_dir(), create=True)
        path = place.socket_path(folder, key)
        choose_backend()
        if not args.no_warm_up:
            warm_up()
        why = single_threaded()
        if why is not None:
            raise place.PlaceError(f"cannot fork safely after the warm-up: {why}")
        listener = bind(path)
        state = _State(key=key, installed=installed, path=path, idle_timeout=args.idle_timeout)
        state.inode = os.lstat(path).st_ino
        say({"ready": key, "pid": os.getpid(), "socket": str(path)})
    except Exception as e:  # said to the starter, which prints it in one line
        say({"error": f"{type(e).__name__}: {e}" if not isinstance(e, place.PlaceError)
             else str(e)})  # fmt: skip
        return 1
    finally:
        if ready is not None:
            ready.close()
    try:
        serve(listener, state)
    finally:
        retire(listener, state)
        log = place.log_path(path.parent, key)  # made by hdplan worker start
        with contextlib.suppress(OSError):
            if stat.S_ISREG(os.lstat(log).st_mode):
                os.unlink(log)
    return 0


def choose_backend() -> None:
    """The OpenGL back end a command would choose for itself (MUJOCO_GL, else the first
    that works: :func:`hdplan.render.backend.select_backend`), before MuJoCo is imported
    here once for every command. With none that works, MuJoCo loads without one and a
    command that renders says so."""
    from hdplan.errors import RenderError
    from hdplan.render.backend import select_backend

    with contextlib.suppress(RenderError):
        select_backend()


if __name__ == "__main__":
    sys.exit(main())
