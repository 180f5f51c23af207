"""The adapter to MuJoCo Studio's web viewer (``mujoco.studio``, MuJoCo 4.0.1).

Imported by :func:`hdplan.view.server.serve` only, since it imports ``mujoco.studio``.
What it uses of Studio, all of it Studio's own way of being extended:

- ``launch_thread.launch_thread``: the viewer runs in a daemon thread and this
  thread drives the simulation side through the returned ``ViewerHandle``
  (``set_model``, then ``sync`` in a loop), as ``launch_web.launch`` does.
- ``web_viewer.WebViewer`` with Studio's GUI, ``app.App`` (play/pause, step,
  speed, keyframe reset, camera), and Studio's ``SimHistory`` scrubber.
- :class:`ReplayControl`, a ``SimPlugin`` that takes the place of Studio's
  ``StepControl`` (physics stepping): on each ``StepEvent`` it sets the pose
  of the replay at the current time instead of integrating physics, and obeys
  the GUI's pause, speed and single-step requests.

What hdplan adds around Studio's server: a guard (:class:`RequestGuard`) that
every HTTP request and WebSocket handshake passes before Studio sees it. It
answers 403 to a request whose ``Host`` is not the viewer's own address (DNS
rebinding), whose ``Origin`` is another page's (a web page open in a browser on
this machine driving the viewer), or that carries neither the per-run secret of
the printed URL (``?token=...``) nor the cookie the page gets with it. The guard
wraps the ``process_request`` hook that Studio's server passes to
``websockets``' ``serve``, in a copy of Studio's server function whose globals
differ from its module's in that one name (Studio itself is not changed).

The other thing changed in Studio: where the viewer listens. ``WebViewer.__init__``
in MuJoCo 4.0.1 sets ``self._host = '::'`` (every interface, IPv4 and IPv6; its
source marks a loopback default as a to-do) and binds it at once, with no
option. :class:`BoundWebViewer` makes ``_host`` a property that ignores that
assignment and returns the address asked for, then checks the bound socket's
own address, so a later Studio that binds elsewhere is refused, not trusted.
"""

from __future__ import annotations

import contextlib
import ipaddress
import secrets
import signal
import socket
import threading
import time
import types
import urllib.parse
from collections.abc import Callable
from typing import Any

import mujoco
from mujoco.studio import app as studio_app
from mujoco.studio import (
    launch_thread,
    messages,
    plugin,
    sim,
    sim_history,
    viewer_protocol,
    web_viewer,
)
from mujoco.studio.web import web_server
from websockets.datastructures import Headers
from websockets.http11 import Request, Response

from hdplan.errors import ViewerError
from hdplan.motion.playback import Playback

__all__ = ["BoundWebViewer", "ReplayControl", "RequestGuard", "run"]

#: Seconds between replay frames (the web viewer streams at 60 Hz).
FRAME_PERIOD = 1.0 / 60.0

#: Seconds the viewer may take to listen on its port.
START_TIMEOUT = 30.0

#: Studio's panels: the options (play/pause, step, speed, keyframes) but not the
#: inspector (noise, controls, sensors: physics a replay has none of); the View
#: menu shows it again.
_GUI = studio_app.Config(show_inspector=False)


class ReplayControl(plugin.SimPlugin):
    """Plays a :class:`Playback` in a loop in place of physics, under the GUI's controls.

    The replay time is ``data.time``: a keyframe reset (``start`` at 0 s,
    ``goal`` at the end) or a history scrub moves it, and the replay goes on
    from there. Paused, the state is left as the GUI put it; a single step jumps
    to the next waypoint. The speed is the GUI's, in percent of the joint speed.

    Args:
      playback: What to play.
      clock, sleep: Wall clock [s] and pause between frames (for tests).
      frame_period: Pause after each frame [s].
    """

    def __init__(
        self,
        playback: Playback,
        *,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
        frame_period: float = FRAME_PERIOD,
    ) -> None:
        self.playback = playback
        self.paused = False
        self.speed = 100.0  # percent
        self._clock, self._sleep, self._frame_period = clock, sleep, frame_period
        self._last: float | None = None
        self._step_requested = False

    def _snapshot(self) -> messages.StepControlSnapshot:
        state = sim.PauseState.NORMAL_PAUSED if self.paused else sim.PauseState.UNPAUSED
        return messages.StepControlSnapshot(pause_state=state, speed=self.speed)

    def _send_if_changes(self) -> contextlib.AbstractContextManager[None]:
        if self._handle is None:  # not attached to a viewer (tests)
            return contextlib.nullcontext()
        return self.handle.send_if_changes(self._snapshot)

    @messages.handler(priority=messages.Priority.INTERNAL)
    def _on_step_control(self, event: messages.StepControlSnapshot) -> bool:
        """The GUI's play/pause and speed."""
        self.paused = event.pause_state != sim.PauseState.UNPAUSED
        self.speed = float(event.speed)
        return True

    @messages.handler(priority=messages.Priority.INTERNAL)
    def _on_pause(self, event: messages.RequestPauseEvent) -> bool:
        """A pause request from the sim side (the history scrubber sends one)."""
        with self._send_if_changes():
            self.paused = event.pause_state != sim.PauseState.UNPAUSED
        return True

    @messages.handler(priority=messages.Priority.INTERNAL)
    def _on_single_step(self, _: messages.SingleStepEvent) -> bool:
        self._step_requested = True
        return True

    @messages.handler(priority=messages.Priority.INTERNAL)
    def _on_step(self, event: messages.StepEvent) -> None:
        self.advance(event.model, event.data)
        self._sleep(self._frame_period)

    def advance(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Move the replay on by the wall time since the last call, unless paused."""
        now = self._clock()
        elapsed = 0.0 if self._last is None else max(0.0, now - self._last)
        self._last = now
        t = float(data.time)
        if self._step_requested:
            self._step_requested = False
            t = self.playback.next_waypoint(t)
        elif not self.paused:
            t = self.playback.wrap(t + elapsed * self.speed / 100.0)
        else:
            return
        data.time = t
        data.qpos[:] = self.playback.qpos_at(t)
        data.qvel[:] = 0.0
        mujoco.mj_forward(model, data)


class RequestGuard:
    """Decides whether a request to the viewer is let in (see the module's docstring).

    Args:
      token: The per-run secret.
      address, port: Where the viewer's socket is bound.
    """

    def __init__(self, token: str, address: str, port: int) -> None:
        self.token = token
        self.port = port
        self.cookie = f"hdplan-view-{port}"
        ip = ipaddress.ip_address(address)
        mapped = getattr(ip, "ipv4_mapped", None)
        self.any_ip = ip.is_unspecified  # 0.0.0.0 or '::': every address of the machine
        self.ips = {mapped or ip}
        self.names = {"localhost"} if (mapped or ip).is_loopback or self.any_ip else set()

    def host_ok(self, host: str) -> bool:
        """Whether a ``Host`` header names this viewer: its address (or localhost) and port."""
        try:
            parts = urllib.parse.urlsplit(f"//{host}")
            name, port = parts.hostname, parts.port
        except ValueError:
            return False
        if name is None or (port or 80) != self.port:
            return False
        if name in self.names:
            return True
        try:
            ip = ipaddress.ip_address(name)
        except ValueError:
            return False  # a domain name: what DNS rebinding sends
        return self.any_ip or ip in self.ips

    def _token_in(self, request: Request) -> str | None:
        query = urllib.parse.urlsplit(request.path).query
        given = urllib.parse.parse_qs(query).get("token", [None])[0]
        if given is not None and secrets.compare_digest(given.encode(), self.token.encode()):
            return given
        return None

    def _cookie_ok(self, request: Request) -> bool:
        for header in request.headers.get_all("Cookie"):
            for part in header.split(";"):
                name, _, value = part.strip().partition("=")
                if name == self.cookie and secrets.compare_digest(
                    value.encode(), self.token.encode()
                ):
                    return True
        return False

    def refusal(self, request: Request) -> Response | None:
        """A 403 response for a request not let in, else None."""
        host = request.headers.get("Host", "")
        if not self.host_ok(host):
            return _forbidden(f"this viewer does not answer for Host {host!r}")
        origin = request.headers.get("Origin")
        if origin is not None and origin.lower() != f"http://{host.lower()}":
            return _forbidden(f"requests from another page ({origin}) are refused")
        if self._token_in(request) is None and not self._cookie_ok(request):
            return _forbidden("open the URL that 'hdplan view' printed (it carries ?token=)")
        return None

    def wrap(self, process_request: Callable[..., Any] | None) -> Callable[..., Any]:
        """Studio's ``process_request`` behind this guard; the page gets the cookie."""

        def guarded(connection: Any, request: Request) -> Any:
            refused = self.refusal(request)
            if refused is not None:
                return refused
            response = None if process_request is None else process_request(connection, request)
            if response is not None and self._token_in(request) is not None:
                response.headers["Set-Cookie"] = (
                    f"{self.cookie}={self.token}; Path=/; HttpOnly; SameSite=Strict"
                )
            return response

        return guarded


def _forbidden(why: str) -> Response:
    body = f"403 Forbidden: {why}\n".encode()
    headers = Headers()
    headers["Content-Type"] = "text/plain; charset=utf-8"
    headers["Content-Length"] = str(len(body))
    headers["Cache-Control"] = "no-store"
    return Response(403, "Forbidden", headers, body)


def _guarded_start(server: Any, guard: RequestGuard) -> None:
    """Start Studio's server thread (``WebServer.start``) with ``guard`` in front.

    The thread runs a copy of Studio's ``_run_server`` whose globals hold a
    ``serve`` that wraps the ``process_request`` hook in the guard.
    """
    run_server = getattr(web_server, "_run_server", None)
    serve = getattr(web_server, "serve", None)
    if not isinstance(run_server, types.FunctionType) or serve is None:
        raise ViewerError(
            f"this mujoco-studio ({studio_version()}) has no server hdplan can guard; "
            "hdplan view needs mujoco-studio 4.0.1 to 4.2"
        )

    def guarded_serve(*args: Any, process_request: Any = None, **kwargs: Any) -> Any:
        return serve(*args, process_request=guard.wrap(process_request), **kwargs)

    namespace = dict(run_server.__globals__)
    namespace["serve"] = guarded_serve
    guarded_run = types.FunctionType(
        run_server.__code__, namespace, run_server.__name__, run_server.__defaults__,
        run_server.__closure__,
    )  # fmt: skip
    if not server.static_files_dir:
        server.start()  # Studio's own message: no web page installed
        return
    server._stop_event.clear()
    server._thread = threading.Thread(
        target=guarded_run, args=(server, server._stop_event), daemon=True
    )
    server._thread.start()


class BoundWebViewer(web_viewer.WebViewer):
    """Studio's ``WebViewer``, listening on ``host`` instead of every interface.

    Args:
      config, endpoint, **kwargs: As for ``WebViewer``.
      host: The IP address to bind.

    Raises:
      ViewerError: The socket ended up bound to another address.
    """

    def __init__(self, config: Any, endpoint: Any, *, host: str, token: str, **kwargs: Any) -> None:
        self._bind_host = host
        self._token = token
        super().__init__(config, endpoint, **kwargs)
        bound = self.address
        if ipaddress.ip_address(bound[0]) != ipaddress.ip_address(host):
            self.close()
            raise ViewerError(
                f"MuJoCo Studio's web viewer bound {bound[0]} instead of {host}; this "
                f"mujoco-studio ({studio_version()}) is not supported by hdplan view"
            )

    def _create_server(self) -> Any:
        """Studio's server, started behind a :class:`RequestGuard` for this socket."""
        server = super()._create_server()
        name = self._http_sock.getsockname()
        guard = RequestGuard(self._token, str(name[0]), int(name[1]))
        # WebViewer.__init__ calls server.start(): the guarded start takes its place.
        server.start = lambda: _guarded_start(server, guard)
        return server

    # WebViewer.__init__ assigns '::' here and binds it; keep the address asked for.
    @property
    def _host(self) -> str:
        return self._bind_host

    @_host.setter
    def _host(self, value: str) -> None:
        del value

    @property
    def address(self) -> tuple[str, int]:
        """The (address, port) the viewer's socket is bound to."""
        name = self._http_sock.getsockname()
        return str(name[0]), int(name[1])

    @property
    def listening(self) -> bool:
        """Whether the socket accepts connections (the server thread listens on it)."""
        try:
            return bool(self._http_sock.getsockopt(socket.SOL_SOCKET, socket.SO_ACCEPTCONN))
        except OSError:  # closed
            return False


def studio_version() -> str:
    import mujoco.studio

    return str(getattr(mujoco.studio, "__version__", "unknown version"))


def run(
    model: mujoco.MjModel,
    playback: Playback,
    *,
    host: str,
    port: int,
    title: str,
    token: str,
    on_ready: Callable[[str, int], None] | None,
) -> None:
    """Start the viewer on ``host``:``port``, replay until Ctrl-C or the viewer closes.

    See :func:`hdplan.view.server.serve`.
    """
    config = viewer_protocol.ViewerConfig(title=title, gfx="web", http_port=port)
    ready = threading.Event()
    viewers: list[BoundWebViewer] = []

    def viewer_thread(endpoint: Any) -> None:
        viewer = BoundWebViewer(
            config, endpoint, host=host, token=token, plugins=[studio_app.App(_GUI)]
        )
        viewers.append(viewer)
        ready.set()
        viewer_protocol.run_viewer_loop(viewer)

    # Ctrl-C also sets a flag: a KeyboardInterrupt that lands inside one of Studio's
    # plugin callbacks (run by handle.sync()) may be caught there, and the loop below
    # must end all the same.
    stop = threading.Event()

    def on_sigint(signum: int, frame: Any) -> None:
        stop.set()
        raise KeyboardInterrupt

    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, on_sigint) if main_thread else None
    handle = launch_thread.launch_thread(
        viewer_thread, sim_plugins=[ReplayControl(playback), sim_history.SimHistory()]
    )
    try:
        handle.set_model(model)
        deadline = time.monotonic() + START_TIMEOUT
        while not (ready.is_set() and viewers[0].listening):
            if not handle.is_running():  # the viewer thread ended: re-raises its error
                raise ViewerError("MuJoCo Studio's web viewer stopped while starting")
            if time.monotonic() > deadline:
                raise ViewerError(
                    f"MuJoCo Studio's web viewer did not listen within {START_TIMEOUT:g} s; "
                    "is 'mujoco-studio-wasm' (its web page) installed?"
                )
            time.sleep(0.05)
        if on_ready is not None:
            on_ready(*viewers[0].address)
        while handle.is_running() and not stop.is_set():
            handle.sync()
    except KeyboardInterrupt:
        pass  # Ctrl-C is how the viewer is stopped
    except RuntimeError as e:  # e.g. the port is taken
        raise ViewerError(f"MuJoCo Studio's web viewer cannot start: {e}") from None
    finally:
        if main_thread:
            signal.signal(signal.SIGINT, previous)
        with contextlib.suppress(RuntimeError):
            handle.close()
