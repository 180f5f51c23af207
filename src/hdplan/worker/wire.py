"""The worker's messages: a 4-byte length, then JSON; a request may carry file
descriptors (the client's standard streams, ``SCM_RIGHTS``).

Requests (client to worker): ``{"op": "run", "argv0", "argv", "cwd", "env", "umask",
"streams", "ignored", "unbuffered", "path0"}`` with the streams' descriptors and the
working folder's attached; ``{"op": "ping"}``;
``{"op": "stop"}``. Answers (worker to client): ``{"pid": N}`` when a run's process is
forked, then ``{"status": S}`` (the wait status of :func:`os.waitpid`) when it ends;
``{"worker": {...}}`` to a ping; ``{"stopping": true}``; ``{"refused": "why"}``.
"""

from __future__ import annotations

import json
import socket
import struct
from typing import Any

MAX_MESSAGE = 4 << 20  # an environment and a command line fit many times over
MAX_FDS = 4  # the three standard streams and the working folder
_LENGTH = struct.Struct(">I")


class WireError(Exception):
    """The other side closed the connection or sent something that is not a message."""


def send(sock: socket.socket, message: dict[str, Any], fds: list[int] | None = None) -> None:
    data = json.dumps(message).encode("ascii")
    payload = _LENGTH.pack(len(data)) + data
    if fds:
        sent = socket.send_fds(sock, [payload], fds)
        payload = payload[sent:]
    if payload:
        sock.sendall(payload)


def receive(sock: socket.socket, *, with_fds: bool = False) -> tuple[dict[str, Any], list[int]]:
    """One message and the descriptors that came with it (their owner is the caller)."""
    fds: list[int] = []
    head = b""
    while len(head) < _LENGTH.size:
        if with_fds and not fds:
            chunk, got, _, _ = socket.recv_fds(sock, _LENGTH.size - len(head), MAX_FDS)
            fds.extend(got)
        else:
            chunk = sock.recv(_LENGTH.size - len(head))
        if not chunk:
            _close(fds)
            raise WireError("connection closed")
        head += chunk
    (size,) = _LENGTH.unpack(head)
    if size > MAX_MESSAGE:
        _close(fds)
        raise WireError(f"message of {size} bytes")
    data = bytearray()
    while len(data) < size:
        chunk = sock.recv(min(size - len(data), 1 << 16))
        if not chunk:
            _close(fds)
            raise WireError("connection closed")
        data += chunk
    try:
        message = json.loads(data)
    except ValueError:
        _close(fds)
        raise WireError("not JSON") from None
    if not isinstance(message, dict):
        _close(fds)
        raise WireError("not a JSON object")
    return message, fds


def _close(fds: list[int]) -> None:
    import os

    for fd in fds:
        os.close(fd)


class Reader:
    """One message read from a non-blocking socket as it arrives (the worker's loop
    never waits on one client): :meth:`feed` on each readable event."""

    def __init__(self, *, with_fds: bool = False) -> None:
        self.with_fds = with_fds
        self.data = bytearray()
        self.fds: list[int] = []

    def feed(self, sock: socket.socket) -> dict[str, Any] | None:
        """The message once complete, None while it is not; WireError if the other side
        closed or sent too much or not JSON (the descriptors received are closed then)."""
        try:
            if self.with_fds:
                chunk, got, _, _ = socket.recv_fds(sock, 1 << 16, MAX_FDS)
                self.fds.extend(got)
            else:
                chunk = sock.recv(1 << 16)
        except (BlockingIOError, InterruptedError):
            return None
        except OSError as e:
            self.close()
            raise WireError(str(e)) from None
        if not chunk:
            self.close()
            raise WireError("connection closed")
        self.data += chunk
        if len(self.data) < _LENGTH.size:
            return None
        (size,) = _LENGTH.unpack(self.data[: _LENGTH.size])
        if size > MAX_MESSAGE or len(self.data) > _LENGTH.size + size:
            self.close()
            raise WireError("message too long")
        if len(self.data) < _LENGTH.size + size:
            return None
        try:
            message = json.loads(self.data[_LENGTH.size :])
        except ValueError:
            self.close()
            raise WireError("not JSON") from None
        if not isinstance(message, dict):
            self.close()
            raise WireError("not a JSON object")
        return message

    def close(self) -> None:
        _close(self.fds)
        self.fds = []
