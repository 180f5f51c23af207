"""``hdplan view`` and ``plan --view``: replay a result in MuJoCo Studio's web viewer
(:mod:`hdplan.view.server`) until Ctrl-C.
"""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING, Any

from hdplan.errors import InvalidOption
from hdplan.render.options import RenderOptions

if TYPE_CHECKING:
    from hdplan.targets import Target


def check_view_args(args: argparse.Namespace) -> None:
    """--host and --port: with a viewer to serve, and an address it can listen on."""
    from hdplan.view.server import LOOPBACK, check_address

    given = [f"--{k}" for k in ("host", "port") if getattr(args, k) is not None]
    if given and not getattr(args, "view", True):
        raise InvalidOption(f"{' and '.join(given)} apply to the viewer: add --view")

    check_address(args.host or LOOPBACK, args.port or 0)


def cmd_view(args: argparse.Namespace) -> int:
    """``hdplan view``: replay a saved result in the web viewer."""
    from hdplan.render.document import load_result

    joint_speed = RenderOptions(joint_speed_deg=args.joint_speed).joint_speed_deg  # checked
    check_view_args(args)
    saved = load_result(args.result, scene_only="view replays an arm in a scene")
    for warning in saved.warnings:
        print(f"hdplan view: warning: {warning}", file=sys.stderr)
    for note in saved.notes:
        print(f"hdplan view: note: {note}", file=sys.stderr)
    playback = None
    if args.show == "simulation":
        from hdplan.motion import simulate as sim

        data = sim.load_simulation_npz(sim.npz_path_for(args.result))
        playback = sim.playback_from_npz(data)
    serve_view(args, saved.target, saved.result, args.show, joint_speed, playback)
    return 0


def serve_view(
    args: argparse.Namespace, target: Target, result: Any, show: str, joint_speed: float,
    playback: Any = None,
) -> None:  # fmt: skip
    """Replay ``show`` at ``joint_speed`` [deg/s] in the web viewer until Ctrl-C
    (``playback``: a simulated rollout's, in real time)."""
    from hdplan.view import server as view

    if playback is None:
        playback = view.playback_from_result(target, result, show=show, joint_speed_deg=joint_speed)
    marks = view.colliding_marks(target, playback)
    model = view.viewer_model(target, playback, reached_goal=result.success)
    host = view.check_address(args.host or view.LOOPBACK, args.port or 0)
    token = view.new_token()  # every request must carry it: the printed URL does

    def ready(address: str, port: int) -> None:
        if not view.is_loopback(address):
            print(
                f"hdplan view: warning: listening on {address}: anyone who can reach port "
                f"{port} controls the viewer (no authentication, no encryption)",
                file=sys.stderr,
            )
        if marks:  # once it serves: a viewer that fails to start says only why
            when = ", ".join(f"{t:.1f} s" for t, _ in marks[: view.MAX_MARKS])
            print(
                f"hdplan view: warning: {len(marks)} segment(s) of this {show} collide "
                f"between cells, from {when} (keyframes collides_1...; plan with --cells "
                "certified)",
                file=sys.stderr,
            )
        where = "this machine only" if view.is_loopback(address) else f"all of {address}"
        pace = "in real time" if show == "simulation" else f"at {joint_speed:g} deg/s"
        print(
            f"hdplan view: {target.source.name}, {result.planner} {show} "
            f"({playback.duration:.1f} s {pace}) at "
            f"{view.url_for(address, port, token)} ({where}; Ctrl-C stops)",
            flush=True,
        )

    view.serve(
        model,
        playback,
        host=host,
        port=args.port or 0,
        title=f"hdplan: {target.name} {result.planner}",
        token=token,
        on_ready=ready,
    )
    print("hdplan view: stopped", flush=True)
