"""The adapter to MuJoCo Studio's web viewer (``mujoco.studio``, MuJoCo 4.0.1).

Imported by :func:`hdplan.view.serve` only, since it imports ``mujoco.studio``.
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

The one thing changed in Studio: where the viewer listens. ``WebViewer.__init__``
in MuJoCo 4.0.1 sets ``self._host = '::'`` (every interface, IPv4 and IPv6; its
source marks a loopback default as a to-do) and binds it at once, with no
option. :class:`BoundWebViewer` makes ``_host`` a property that ignores that
assignment and returns the address asked for, then checks the bound socket's
own address, so a later Studio that binds elsewhere is refused, not trusted.
"""

from __future__ import annotations

import contextlib
import ipaddress
import signal
import socket
import threading
import time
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

from hdplan.errors import ViewerError
from hdplan.playback import Playback

__all__ = ["BoundWebViewer", "ReplayControl", "run"]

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


class BoundWebViewer(web_viewer.WebViewer):
    """Studio's ``WebViewer``, listening on ``host`` instead of every interface.

    Args:
      config, endpoint, **kwargs: As for ``WebViewer``.
      host: The IP address to bind.

    Raises:
      ViewerError: The socket ended up bound to another address.
    """

    def __init__(self, config: Any, endpoint: Any, *, host: str, **kwargs: Any) -> None:
        self._bind_host = host
        super().__init__(config, endpoint, **kwargs)
        bound = self.address
        if ipaddress.ip_address(bound[0]) != ipaddress.ip_address(host):
            self.close()
            raise ViewerError(
                f"MuJoCo Studio's web viewer bound {bound[0]} instead of {host}; this "
                f"mujoco-studio ({studio_version()}) is not supported by hdplan view"
            )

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
    on_ready: Callable[[str, int], None] | None,
) -> None:
    """Start the viewer on ``host``:``port``, replay until Ctrl-C or the viewer closes.

    See :func:`hdplan.view.serve`.
    """
    config = viewer_protocol.ViewerConfig(title=title, gfx="web", http_port=port)
    ready = threading.Event()
    viewers: list[BoundWebViewer] = []

    def viewer_thread(endpoint: Any) -> None:
        viewer = BoundWebViewer(config, endpoint, host=host, plugins=[studio_app.App(_GUI)])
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
