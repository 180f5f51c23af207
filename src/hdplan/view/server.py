"""Watch a result in a browser: MuJoCo Studio's web viewer replays the path in a loop.

``hdplan view RESULT.json`` (and ``hdplan plan ... --view``) loads the result's
scene, held joints at the hold pose, into MuJoCo Studio's web viewer
(``mujoco.studio``, shipped with MuJoCo 4) and plays the path, or the whole
motion, in a loop at the joint speed. The viewer's own controls do the rest:
pause and play (space), one waypoint forward (the step button), the speed, the
history scrubber, and the keyframes ``start`` and ``goal`` that this module adds
to the model (the Reset button loads the selected one), the camera by mouse.

What is shown is a :class:`Playback`: the trajectory's waypoints as full ``qpos``
rows with the times they are reached, max-joint-displacement timing as for the
videos (:mod:`hdplan.render.replay`). Nothing here imports ``mujoco.studio``:
:func:`serve` imports the adapter :mod:`hdplan.view.studio` when it is called, so a
missing or unsupported MuJoCo Studio is a clear error, not an import failure.

The viewer listens on 127.0.0.1 unless another address is asked for: MuJoCo
4.0.1's web viewer itself binds every interface, without authentication or
encryption, so :mod:`hdplan.view.studio` makes it bind the address given here.
"""

from __future__ import annotations

import errno
import ipaddress
import math
import secrets
import socket
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from hdplan.errors import InvalidOption, ViewerError
from hdplan.motion.playback import Playback
from hdplan.render.replay import grid_trajectory, qpos_from_q
from hdplan.result import PlanResult
from hdplan.targets import SceneTarget, Target

if TYPE_CHECKING:
    import mujoco

__all__ = [
    "LOOPBACK",
    "Playback",
    "check_address",
    "new_token",
    "parse_port",
    "playback_from_result",
    "serve",
    "url_for",
    "viewer_model",
]

FloatArray = npt.NDArray[np.float64]

#: The address the viewer listens on unless asked otherwise.
LOOPBACK = "127.0.0.1"

#: The package that ships ``mujoco.studio`` (a dependency of ``mujoco`` >= 4.0).
STUDIO_PACKAGE = "mujoco-studio"


def playback_from_result(
    target: Target,
    result: PlanResult,
    *,
    show: str = "path",
    joint_speed_deg: float = 90.0,
    dwell: float = 1.0,
) -> Playback:
    """The replay of a result's path (or whole motion) on its scene.

    Args:
      target: The scene the result was planned on.
      result: The result.
      show: "path" (the selected path), "motion" (everything the robot did) or
        "refined" (the learned path of a result planned with ``refine=True``).
      joint_speed_deg: Speed of the fastest joint [deg/s], > 0.
      dwell: Seconds at the last pose before the loop restarts.

    Raises:
      InvalidOption: Not a scene, a bad ``show`` or speed, or nothing to replay.
    """
    if not isinstance(target, SceneTarget):
        raise InvalidOption("view shows an arm: the result must be planned on an MJCF scene")
    if show not in ("path", "motion", "refined"):
        raise InvalidOption(f"show must be 'path', 'motion' or 'refined', got {show!r}")
    if not (math.isfinite(joint_speed_deg) and joint_speed_deg > 0):
        raise InvalidOption(f"--joint-speed must be a number > 0, got {joint_speed_deg}")
    cells = {"path": result.path, "motion": result.motion, "refined": result.refined_path}[show]
    if not cells:
        hint = ""
        if show == "path" and result.motion:
            hint = "; try --show motion"
        elif show == "refined" and result.success:
            hint = "; plan with --refine for the learned path"
        raise InvalidOption(
            f"the result has no {show} to replay (status {result.status.value}){hint}"
        )
    # The replay limits of 'hdplan render' (its frames at 30 fps), before the waypoints
    # are made: a result of millions of cells is refused, not served.
    from hdplan.render.outputs import MAX_FRAMES, check_render_length

    if len(cells) > MAX_FRAMES:
        raise InvalidOption(
            f"the result's {show} has {len(cells):,} cells, more than the {MAX_FRAMES:,} a "
            "replay may have (as for 'hdplan render'); plan at a lower resolution"
        )
    try:
        check_render_length(
            target.path_q_rad(list(cells)), fps=30.0, joint_speed_deg=joint_speed_deg,
            width=1, height=1, video=False,
        )  # fmt: skip
    except InvalidOption as e:
        raise InvalidOption(
            f"the result's {show} is too long to replay: {str(e).split(': lower')[0]}; "
            "raise --joint-speed, or plan at a lower resolution"
        ) from None
    traj = grid_trajectory(
        target.grid,
        list(cells),
        joint_speed=math.radians(joint_speed_deg),
        fps=30.0,  # only the waypoints and their times are used
        q_start_rad=target.q_start_rad,
        q_goal_rad=target.q_goal_rad if result.success else None,
    )
    scene = target.scene
    rows = qpos_from_q(traj.waypoints_rad, hold_qpos=scene.hold_qpos, qpos_adr=scene.qpos_adr)
    return Playback(times=np.asarray(traj.waypoint_times), qpos=rows, dwell=dwell)


def viewer_model(
    target: Target, playback: Playback, *, reached_goal: bool = True
) -> mujoco.MjModel:
    """The scene's model with hdplan's keyframes, for the viewer.

    The model is compiled again from the scene's file (the viewer needs its own),
    with its keyframes replaced by ``start`` (time 0) and ``goal`` (the time the
    replay reaches it; ``end`` when the planner did not reach the goal), so the
    viewer's Reset button shows either pose, and ``qpos0`` is the start pose, so
    a plain reset shows the start too. Segments of the replay that collide between
    cells (:func:`colliding_marks`) are marked by keyframes ``collides_1``,
    ``collides_2``, ... (the first :data:`MAX_MARKS`): the viewer's keyframe list
    names them and Reset shows the pose where each begins.
    """
    import mujoco

    spec = mujoco.MjSpec.from_file(str(target.source))
    for key in list(spec.keys):
        spec.delete(key)
    spec.add_key(name="start", time=0.0, qpos=playback.qpos[0].tolist())
    spec.add_key(
        name="goal" if reached_goal else "end",
        time=playback.duration,
        qpos=playback.qpos[-1].tolist(),
    )
    for k, (t, q) in enumerate(colliding_marks(target, playback)[:MAX_MARKS], start=1):
        spec.add_key(name=f"collides_{k}", time=t, qpos=q.tolist())
    model = spec.compile()
    if model.nq != playback.qpos.shape[1]:
        raise ViewerError(
            f"{target.source} compiles to nq = {model.nq}, but the replay has "
            f"{playback.qpos.shape[1]} coordinates per pose; was the scene file changed?"
        )
    model.qpos0[:] = playback.qpos[0]
    return model


#: Colliding segments marked by a keyframe in the viewer, at most.
MAX_MARKS = 10


def colliding_marks(target: Target, playback: Playback) -> list[tuple[float, FloatArray]]:
    """(time [s], qpos) where each colliding segment of the replay begins (checked as
    :func:`hdplan.mujoco.between.colliding_segments` checks them); empty for a clean replay."""
    from hdplan.mujoco.between import colliding_segments

    if not isinstance(target, SceneTarget):
        return []
    scene = target.scene
    hit = colliding_segments(scene, playback.qpos[:, scene.qpos_adr])
    return [(float(playback.times[i]), np.asarray(playback.qpos[i])) for i in np.flatnonzero(hit)]


def check_address(host: str, port: int) -> str:
    """The normalised IP address to listen on; raise InvalidOption for a bad one.

    The address must be one of this machine's (or a wildcard): it is tried with
    a throw-away socket, so that an address of another machine is said to be
    one, not reported later as a port in use.
    """
    text = host.strip("[]")
    try:
        if not text.isascii():
            raise ValueError(text)
        address = ipaddress.ip_address(text)
    except ValueError:
        raise InvalidOption(
            f"--host must be an IP address such as 127.0.0.1 (this machine only, the "
            f"default), ::1 or 0.0.0.0 (every interface), got {host!r}"
        ) from None
    if isinstance(port, bool) or not (isinstance(port, int) and 0 <= port <= 65535):
        raise InvalidOption(f"--port must be a port number 1-65535 (or 0: a free one), got {port}")
    family = socket.AF_INET6 if address.version == 6 else socket.AF_INET
    try:
        with socket.socket(family, socket.SOCK_STREAM) as s:
            s.bind((str(address), 0))
    except OSError as e:
        if e.errno == errno.EADDRNOTAVAIL:
            raise InvalidOption(
                f"--host {address} is not an address of this machine, so the viewer cannot "
                "listen on it; give one of its addresses (127.0.0.1, the default: this "
                "machine only; 0.0.0.0: every interface)"
            ) from None
        if e.errno == errno.EAFNOSUPPORT:
            raise InvalidOption(
                f"--host {address}: this machine has no IPv{address.version}; give 127.0.0.1"
            ) from None
        raise InvalidOption(f"--host {address} cannot be listened on: {e.strerror}") from None
    return str(address)


def parse_port(text: str) -> int:
    """A ``--port`` value: ASCII digits only (``int`` would read ``"٣"`` as 3)."""
    if not (text.isascii() and text.isdigit()) or int(text) > 65535:
        raise InvalidOption(
            f"--port must be a port number 1-65535 in ASCII digits (or 0: a free one), got {text!r}"
        )
    return int(text)


def new_token() -> str:
    """A per-run secret for the viewer's URL (128 random bits, URL-safe)."""
    return secrets.token_urlsafe(16)


def url_for(host: str, port: int, token: str | None = None) -> str:
    """The URL a browser opens for a viewer listening on ``host``:``port``.

    With ``token``, the URL carries it (``?token=...``): the viewer answers 403 to
    a request without it (see :mod:`hdplan.view.studio`).
    """
    shown = {"0.0.0.0": LOOPBACK, "::": "::1"}.get(host, host)
    base = f"http://[{shown}]:{port}/" if ":" in shown else f"http://{shown}:{port}/"
    return base if token is None else f"{base}?token={token}"


def is_loopback(host: str) -> bool:
    """Whether ``host`` (an IP address) is reachable from this machine only."""
    return ipaddress.ip_address(host).is_loopback


def serve(
    model: mujoco.MjModel,
    playback: Playback,
    *,
    host: str = LOOPBACK,
    port: int = 0,
    title: str = "hdplan",
    token: str | None = None,
    on_ready: Callable[[str, int], None] | None = None,
) -> None:
    """Serve the replay in MuJoCo Studio's web viewer until Ctrl-C; block meanwhile.

    Args:
      model: What to show (:func:`viewer_model`).
      playback: What to replay.
      host: The IP address to listen on; 127.0.0.1 (this machine only) by default.
      port: The TCP port; 0 takes the first free one from 8080 on.
      title: The viewer's title.
      token: The secret every request must carry (in the URL's query, or the
        cookie the page gets with it); default a new one (:func:`new_token`).
        Requests whose Host is not the viewer's address, and WebSocket
        handshakes or requests from another page's Origin, are refused too.
      on_ready: Called with the address and port once the viewer listens.

    Raises:
      InvalidOption: A bad address or port.
      ViewerError: MuJoCo Studio is missing or unsupported, or the viewer cannot
        listen there (e.g. the port is taken).
    """
    host = check_address(host, port)
    try:
        # Local: hdplan.view.studio imports mujoco, which reads MUJOCO_GL once.
        from hdplan.view import studio
    except (ImportError, AttributeError) as e:
        raise ViewerError(
            f"hdplan view needs MuJoCo Studio's web viewer (the {STUDIO_PACKAGE!r} package, "
            f"installed with mujoco >= 4.0.1): {type(e).__name__}: {e}. Install it with: "
            "pip install 'mujoco>=4.0.1'"
        ) from None
    studio.run(
        model, playback, host=host, port=port, title=title, token=token or new_token(),
        on_ready=on_ready,
    )  # fmt: skip
