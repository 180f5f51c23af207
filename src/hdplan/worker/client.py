"""Hand a command to a warm worker (:mod:`hdplan.worker`), or say there is none.

Runs before anything heavy is imported: the standard library and
:mod:`hdplan.worker.place` only.
"""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import sys
from collections.abc import Sequence
from types import FrameType

from hdplan.worker import place, wire

#: Exit status when the worker died before the command it ran had ended.
EXIT_WORKER_LOST = 70
#: How long the client waits for the worker to start the command (it forks at once
#: unless the machine is swamped); then the command runs in its own process.
ANSWER_TIMEOUT_S = 30.0
#: Signals the command's process receives as the client receives them (Ctrl-C, a kill).
FORWARDED = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT,
             signal.SIGUSR1, signal.SIGUSR2)  # fmt: skip


def suits(argv: Sequence[str]) -> bool:
    """Whether a warm worker may run argv: not ``hdplan worker ...`` itself, and not
    ``--gl`` (the OpenGL back end is chosen when MuJoCo is first imported, which the
    worker has done)."""
    words = [a for a in argv if not a.startswith("-")]
    if words[:1] == ["worker"]:
        return False
    if any(a == "--gl" or a.startswith("--gl=") for a in argv):
        return False
    return not _terminal_stops_background_writes()


def _terminal_stops_background_writes() -> bool:
    """Whether stdout or stderr is a terminal set to stop a background process that
    writes to it (``stty tostop``): the worker's command runs outside the terminal's
    foreground process group, so it would stop at its first line."""
    import termios

    for fd in (1, 2):
        try:
            if os.isatty(fd) and termios.tcgetattr(fd)[3] & termios.TOSTOP:
                return True
        except (OSError, termios.error):
            continue
    return False


def connect(env: dict[str, str] | None = None) -> socket.socket | None:
    """A connection to the worker that serves this environment, or None."""
    try:
        folder = place.check_dir(place.worker_dir(env), create=False)
        path = place.socket_path(folder, place.worker_key(env))
    except (place.PlaceError, OSError):
        return None
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        sock.connect(os.fsdecode(path))
    except OSError:  # none listening (never started, stopped, or killed)
        sock.close()
        return None
    return _above_streams(sock)


def _above_streams(sock: socket.socket) -> socket.socket:
    """sock on a descriptor above 2: with stdin, stdout or stderr closed, a new socket
    takes that number, and would be passed to the command as that stream."""
    if sock.fileno() > 2:
        return sock
    import fcntl

    fd = fcntl.fcntl(sock.fileno(), fcntl.F_DUPFD_CLOEXEC, 3)
    sock.close()
    return socket.socket(fileno=fd)


def served(argv: Sequence[str] | None = None) -> int | None:
    """Run the command argv (``sys.argv[1:]``) in a warm worker and return its exit
    status; None when no worker serves it (the caller runs it in this process)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if place.switched_off() or not suits(argv):
        return None
    try:
        cwd = os.getcwd()
    except OSError:  # the working folder was removed: let the command say so itself
        return None
    streams = [fd for fd in (0, 1, 2) if _is_open(fd)]  # before any descriptor is made
    sock = connect()
    if sock is None:
        if place.auto_start():
            start_in_background()
        return None
    try:
        here = os.open(".", os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
    except OSError:
        sock.close()
        return None
    try:
        with sock:
            return _run(sock, argv, cwd, streams, here)
    finally:
        os.close(here)


def start_in_background() -> None:
    """``hdplan worker start`` in its own session, its output discarded (for
    ``HDPLAN_WORKER=auto``): it waits while another start of the same worker runs,
    then finds that one running and exits."""
    import subprocess

    flags = subprocess._args_from_interpreter_flags()  # type: ignore[attr-defined]
    with contextlib.suppress(OSError):
        subprocess.Popen(
            [sys.executable, *flags, "-m", "hdplan", "worker", "start"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            start_new_session=True,
        )  # fmt: skip


def _run(
    sock: socket.socket, argv: list[str], cwd: str, streams: list[int], here: int
) -> int | None:
    # Signals this process ignores (nohup, a script's '&') stay ignored in the command.
    ignored = [int(s) for s in FORWARDED if signal.getsignal(s) is signal.SIG_IGN]
    request = {
        "op": "run",
        "argv0": sys.argv[0] if sys.argv else "hdplan",
        "argv": argv,
        "cwd": cwd,  # the descriptor after the streams is the folder itself (fchdir)
        "env": dict(os.environ),
        "umask": _umask(),
        "streams": streams,
        "ignored": ignored,
        # python -u (no sys.flags field): stdout written through, as here.
        "unbuffered": bool(getattr(sys.stdout, "write_through", False)),
        "path0": sys.path[0] if sys.path else "",
    }
    pending: list[int] = []
    started = False
    answers = wire.Reader()  # the pid, then the status (both may come in one read)

    def forward(signum: int, frame: FrameType | None) -> None:
        if not started:
            pending.append(signum)
            return
        try:
            wire.send(sock, {"signal": signum})
        except OSError:
            pass  # the worker is gone; the read below says so

    old = {s: signal.signal(s, forward) for s in FORWARDED if int(s) not in ignored}
    try:
        try:
            sock.settimeout(ANSWER_TIMEOUT_S)
            wire.send(sock, request, [*streams, here])
            answer = wire.receive(sock, answers)
            sock.settimeout(None)
        except (OSError, wire.WireError):  # (a timeout too: the worker ends what it forks)
            answer = {}
        if "pid" not in answer:  # refused, or the worker stopped meanwhile: nothing ran
            return None if not pending else _run_here_interrupted(pending)
        started = True
        for signum in pending:
            forward(signum, None)
        try:
            answer = wire.receive(sock, answers)
        except (OSError, wire.WireError):
            answer = {}
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
    if "status" not in answer:
        sys.stderr.write("hdplan: the worker stopped before the command ended (run it again, "
                         f"or with {place.SWITCH}=0 in its own process)\n")  # fmt: skip
        return EXIT_WORKER_LOST
    code = os.waitstatus_to_exitcode(int(answer["status"]))
    if code < 0:  # the command's process was killed: end the same way
        if sys.stdout is not None:
            with contextlib.suppress(OSError, ValueError):
                sys.stdout.flush()
        signal.signal(-code, signal.SIG_DFL)
        os.kill(os.getpid(), -code)
        return 128 - code
    return code


def _run_here_interrupted(pending: list[int]) -> int:
    """A signal came before the worker had started the command: nothing ran."""
    if pending[0] == signal.SIGINT:
        sys.stderr.write("hdplan: interrupted\n")
        return 130
    signal.signal(pending[0], signal.SIG_DFL)
    os.kill(os.getpid(), pending[0])
    return 128 + pending[0]


def _is_open(fd: int) -> bool:
    try:
        os.fstat(fd)
    except OSError:
        return False
    return True


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask
