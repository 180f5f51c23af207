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


def receive(sock: socket.socket, reader: Reader | None = None) -> dict[str, Any]:
    """The next message on a blocking socket. reader: the connection's own, when more
    than one message is read from it (what arrived after one message is kept there)."""
    reader = Reader() if reader is None else reader
    while not reader.messages:
        reader.feed(sock)
    return reader.messages.pop(0)


def _close(fds: list[int]) -> None:
    import os

    for fd in fds:
        os.close(fd)


class Reader:
    """The messages of one connection, read as they arrive: :meth:`feed` once per
    readable event (the worker's loop never waits on one client), then take
    :attr:`messages` in order; several may come in one read."""

    def __init__(self, *, with_fds: bool = False) -> None:
        self.with_fds = with_fds
        self.data = bytearray()
        self.fds: list[int] = []
        self.messages: list[dict[str, Any]] = []

    def feed(self, sock: socket.socket) -> None:
        """Read what has arrived (one recv) and add the messages it completes; WireError
        if the other side closed or sent too much or not JSON (the descriptors received
        are closed then)."""
        try:
            if self.with_fds:
                chunk, got, _, _ = socket.recv_fds(sock, 1 << 16, MAX_FDS)
                self.fds.extend(got)
            else:
                chunk = sock.recv(1 << 16)
        except (BlockingIOError, InterruptedError):
            return
        except OSError as e:
            self.close()
            raise WireError(str(e)) from None
        if not chunk:
            self.close()
            raise WireError("connection closed")
        self.data += chunk
        while len(self.data) >= _LENGTH.size:
            (size,) = _LENGTH.unpack(self.data[: _LENGTH.size])
            if size > MAX_MESSAGE:
                self.close()
                raise WireError(f"message of {size} bytes")
            end = _LENGTH.size + size
            if len(self.data) < end:
                return
            body = bytes(self.data[_LENGTH.size : end])
            del self.data[:end]
            try:
                message = json.loads(body)
            except ValueError:
                self.close()
                raise WireError("not JSON") from None
            if not isinstance(message, dict):
                self.close()
                raise WireError("not a JSON object")
            self.messages.append(message)

    def close(self) -> None:
        _close(self.fds)
        self.fds = []
