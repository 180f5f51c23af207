"""A simulated run's record: how it ended, its trajectory file, and its pictures.

:class:`Simulation` is what :func:`hdplan.motion.simulate.simulate` returns: its
status (:class:`SimStatus`), the recorded arrays and the JSON summary. The record is
written beside the result JSON as ``<stem>.sim.npz`` (:func:`write_simulation_npz`,
atomically, never over a file hdplan did not make) and read back by
:func:`load_simulation_npz`; the rollout's video and time plot are made from it
(:func:`render_simulation`, :func:`plot_simulation`) and the viewer replays it
(:func:`playback_from_npz`).
"""

from __future__ import annotations

import dataclasses
import enum
import io
import json
import math
import os
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from hdplan.errors import InvalidOption
from hdplan.files import atomic_output
from hdplan.targets import SceneTarget

__all__ = [
    "SIM_FORMAT",
    "SimStatus",
    "Simulation",
    "check_simulation_output",
    "frame_rows",
    "load_simulation_npz",
    "npz_path_for",
    "playback_from_npz",
    "plot_path_for",
    "plot_simulation",
    "record_dict",
    "record_simulation",
    "render_simulation",
    "write_simulation_npz",
]

FloatArray = npt.NDArray[np.float64]

#: The marker of a trajectory file hdplan wrote (``<stem>.sim.npz``).
SIM_FORMAT = "hdplan-sim/1"


class SimStatus(enum.Enum):
    """How a simulated execution ended."""

    SUCCESS = "success"
    CONTACT = "contact"
    TRACKING_ERROR = "tracking_error"
    GOAL_NOT_REACHED = "goal_not_reached"
    UNSTABLE = "unstable"

    @property
    def message(self) -> str:
        return _MESSAGES[self]


_MESSAGES = {
    SimStatus.SUCCESS: "the arm followed the trajectory and reached its end",
    SimStatus.CONTACT: "stopped: the arm touched an obstacle (a penetrating contact)",
    SimStatus.TRACKING_ERROR: "stopped: a joint left its reference by more than the tolerance",
    SimStatus.GOAL_NOT_REACHED: "the arm did not settle within the goal tolerance",
    SimStatus.UNSTABLE: "stopped: the simulation diverged (non-finite state)",
}


@dataclasses.dataclass(frozen=True)
class Simulation:
    """A simulated execution: its summary and its record.

    Attributes:
      status: How it ended.
      joint_names: (m,) the planned joints.
      t: (T,) step times [s].
      qpos, qvel: (T, m) the planned joints' positions [rad] and velocities [rad/s].
      ctrl, force: (T, m) their actuators' control inputs and forces.
      qpos_ref, qvel_ref: (T, m) the reference.
      qpos_full: (T, nq) every joint (what the video and viewer replay).
      hold_error_deg: Largest distance of a held joint from the hold pose [deg].
      info: The JSON summary (:meth:`to_dict`), without the arrays.
    """

    status: SimStatus
    joint_names: tuple[str, ...]
    t: FloatArray
    qpos: FloatArray
    qvel: FloatArray
    ctrl: FloatArray
    force: FloatArray
    qpos_ref: FloatArray
    qvel_ref: FloatArray
    qpos_full: FloatArray
    hold_error_deg: float
    info: dict[str, Any]

    @property
    def success(self) -> bool:
        return self.status is SimStatus.SUCCESS

    def to_dict(self) -> dict[str, Any]:
        """The result JSON's ``simulation`` object."""
        return dict(self.info)

    def summary(self) -> str:
        """One line for humans."""
        i = self.info
        ratio = i["max_force_ratio"]
        force = "n/a" if ratio is None else f"{ratio:.2f}"
        return (
            f"simulation: {self.status.value} duration={i['duration_s']:.2f}s "
            f"tracking max={i['max_tracking_error_deg']:.3f} "
            f"rms={i['rms_tracking_error_deg']:.3f} deg, max speed "
            f"{i['max_speed_ratio']:.3f} of {i['vmax_deg_s']:g} deg/s, force ratio {force}, "
            f"contacts={i['contacts']} wall={i['wall_time_s']:.2f}s"
        )


def npz_path_for(json_path: str | os.PathLike[str]) -> Path:
    """``<stem>.sim.npz`` beside a result JSON."""
    p = Path(json_path)
    return p.with_name(p.stem + ".sim.npz")


def check_simulation_output(path: str | os.PathLike[str]) -> None:
    """Raise InvalidOption unless ``path`` is free or a trajectory file hdplan wrote."""
    p = Path(path)
    if p.is_dir():
        raise InvalidOption(f"{p} is a folder; the trajectory file cannot be written there")
    if not p.exists() and not p.is_symlink():
        return
    if not p.is_file():
        raise InvalidOption(f"{p} exists and is not a regular file; refusing to replace it")
    if _sim_format(p) != SIM_FORMAT:
        raise InvalidOption(
            f"{p} exists and was not written by hdplan's simulation; refusing to replace "
            "it: move it away or write the result elsewhere (--json=PATH)"
        )


def _sim_format(p: Path) -> str | None:
    try:
        with zipfile.ZipFile(p) as z, z.open("format.npy") as f:
            return str(np.load(io.BytesIO(f.read()), allow_pickle=False))
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        return None


def write_simulation_npz(path: str | os.PathLike[str], sim: Simulation) -> Path:
    """Write the trajectory file atomically (never over a file hdplan did not make).

    Arrays: ``t`` (T,) [s]; ``qpos``, ``qvel`` (T, m) the planned joints [rad, rad/s];
    ``ctrl``, ``force`` (T, m) their actuators' inputs and forces; ``qpos_ref``,
    ``qvel_ref`` (T, m) the reference; ``qpos_full`` (T, nq); ``joint_names`` (m,);
    ``format`` ("hdplan-sim/1"); ``info`` (the JSON summary, as a string).
    """
    p = Path(path)
    check_simulation_output(p)
    with atomic_output(p) as tmp, open(tmp, "wb") as f:
        np.savez_compressed(
            f, format=np.array(SIM_FORMAT), t=sim.t, qpos=sim.qpos, qvel=sim.qvel,
            ctrl=sim.ctrl, force=sim.force, qpos_ref=sim.qpos_ref, qvel_ref=sim.qvel_ref,
            qpos_full=sim.qpos_full, joint_names=np.array(sim.joint_names),
            info=np.array(json.dumps(sim.info)),
        )  # fmt: skip
    return p


def load_simulation_npz(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The arrays of a trajectory file (:func:`write_simulation_npz`).

    Raises:
      InvalidOption: Missing, or not a file hdplan's simulation wrote.
    """
    p = Path(path)
    if not p.is_file():
        raise InvalidOption(
            f"no simulated trajectory at {p}: simulate first ('hdplan simulate RESULT.json')"
        )
    if _sim_format(p) != SIM_FORMAT:
        raise InvalidOption(f"{p} is not a trajectory file written by hdplan's simulation")
    with np.load(p, allow_pickle=False) as z:
        out: dict[str, Any] = {k: z[k] for k in z.files}
    out["info"] = json.loads(str(out["info"]))
    return out


def frame_rows(qpos_full: FloatArray, t: FloatArray, fps: float) -> tuple[FloatArray, FloatArray]:
    """(F,) frame times 0, 1/fps, ... (real time; the record's end included) and the
    (F, nq) rows of a record at them."""
    if len(t) == 0:
        raise InvalidOption("the simulation recorded nothing to render")
    end = float(t[-1])
    times = np.arange(math.floor(end * fps + 1e-9) + 1) / fps
    if end - times[-1] > 1e-9:
        times = np.append(times, end)
    idx = np.clip(np.searchsorted(t, times - 1e-12), 0, len(t) - 1)
    return times, np.asarray(qpos_full[idx], dtype=np.float64)


def playback_from_npz(data: dict[str, Any], *, fps: float = 60.0, dwell: float = 1.0) -> Any:
    """The viewer's :class:`hdplan.motion.playback.Playback` of a recorded rollout, at fps."""
    from hdplan.motion.playback import Playback

    t = np.asarray(data["t"], dtype=np.float64)
    times, rows = frame_rows(np.asarray(data["qpos_full"]), t, fps)
    return Playback(times=times, qpos=rows, dwell=dwell)


def plot_simulation(data: dict[str, Any], path: str | os.PathLike[str], *, title: str = "") -> Path:
    """Joint angles, velocities and tracking error against time (PNG/SVG/PDF), atomically.

    Args:
      data: A record: :func:`load_simulation_npz`'s dict or :func:`record_dict`.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(data["t"])
    q = np.degrees(np.asarray(data["qpos"]))
    qr = np.degrees(np.asarray(data["qpos_ref"]))
    v = np.degrees(np.asarray(data["qvel"]))
    names = [str(n) for n in data["joint_names"]]
    info = data["info"]
    fig, axes = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True, constrained_layout=True)
    for j, n in enumerate(names):
        (line,) = axes[0].plot(t, q[:, j], lw=1.2, label=n)
        axes[0].plot(t, qr[:, j], lw=0.8, ls="--", color=line.get_color())
        axes[1].plot(t, v[:, j], lw=1.0, color=line.get_color())
        axes[2].plot(t, np.abs(q[:, j] - qr[:, j]), lw=1.0, color=line.get_color())
    vmax = float(info["vmax_deg_s"])
    for s in (-1, 1):
        axes[1].axhline(s * vmax, color="0.4", lw=0.8, ls=":")
    axes[0].set_ylabel("joint angle [deg]\n(dashed: reference)")
    axes[1].set_ylabel("velocity [deg/s]\n(dotted: limit)")
    axes[2].set_ylabel("tracking error [deg]")
    axes[2].set_xlabel("time [s]")
    axes[0].legend(loc="best", fontsize=8)
    head = f"{title}: " if title else ""
    axes[0].set_title(
        f"{head}{info['status']}, {info['duration_s']:.2f} s, max error "
        f"{info['max_tracking_error_deg']:.3f} deg (vmax {vmax:g} deg/s, amax "
        f"{float(info['amax_deg_s2']):g} deg/s^2)",
        fontsize=9,
    )
    p = Path(path)
    with atomic_output(p) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return p


def record_dict(sim: Simulation) -> dict[str, Any]:
    """The record as :func:`load_simulation_npz` returns it."""
    return {
        "t": sim.t, "qpos": sim.qpos, "qvel": sim.qvel, "ctrl": sim.ctrl, "force": sim.force,
        "qpos_ref": sim.qpos_ref, "qvel_ref": sim.qvel_ref, "qpos_full": sim.qpos_full,
        "joint_names": np.array(sim.joint_names), "info": sim.info,
    }  # fmt: skip


def record_simulation(
    target: SceneTarget,
    sim: Simulation,
    *,
    json_path: str | os.PathLike[str],
    doc: dict[str, Any],
) -> list[Path]:
    """Write ``<stem>.sim.npz`` beside the result JSON, then the JSON with its
    ``simulation`` object (both atomically); return the files written."""
    from hdplan.render.document import write_json

    npz = npz_path_for(json_path)
    info = {**sim.to_dict(), "trajectory_file": npz.name}
    written = [write_simulation_npz(npz, dataclasses.replace(sim, info=info))]
    doc["simulation"] = info
    written.append(write_json(json_path, doc))
    return written


def render_simulation(
    target: SceneTarget,
    sim: Simulation,
    *,
    video: str | os.PathLike[str] | None = None,
    plot: str | os.PathLike[str] | None = None,
    fps: float = 30.0,
    width: int = 640,
    height: int = 480,
    camera: Any = None,
    quality: bool | None = None,
    gl: str | None = None,
) -> list[Path]:
    """The rollout's video (real time at ``fps``) and its time plot; the files written."""
    written: list[Path] = []
    if video is not None:
        import hdplan.render as hr

        _, rows = frame_rows(sim.qpos_full, sim.t, fps)
        written.append(
            hr.render_motion_video(
                target.scene.model, rows, video, fps=fps, width=width, height=height,
                camera=camera, quality=quality, backend=gl,
            )
        )  # fmt: skip
    if plot is not None:
        written.append(plot_simulation(record_dict(sim), plot, title=target.name))
    return written


def plot_path_for(video: str | os.PathLike[str]) -> Path:
    """The time plot beside a video: ``<video stem>_plot.png``."""
    p = Path(video)
    return p.with_name(p.stem + "_plot.png")
