"""Shared test set-up.

MuJoCo fixes its OpenGL back end when it is first imported, and pytest imports the
test modules in alphabetical order: choose the back end (EGL, else OSMesa) before
any test module imports mujoco, so that in-process rendering tests can run.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt

import hdplan.render
from hdplan.benchmarks import benchmarks_dir
from hdplan.errors import RenderError

with contextlib.suppress(RenderError):
    hdplan.render.select_backend()

import mujoco

REPO = Path(__file__).resolve().parents[1]
MODELS = REPO / "models"
# The Moving AI maps: shipped under models/maps/movingai/, or $HDPLAN_BENCHMARKS.
BENCHMARKS = benchmarks_dir()
# The shipped scenes: every MJCF scene, the default one, the one with no path.
SCENES = sorted(MODELS.glob("**/scene*.xml"))
DEFAULT_SCENE = MODELS / "hd_arm" / "scene.xml"
NO_PATH_SCENE = MODELS / "hd_arm" / "scene_ring.xml"


def write_mjcf(folder: Path, xml: str, name: str = "model.xml") -> Path:
    """A tiny inline MJCF model written to ``folder/name`` (the tests build them from strings)."""
    path = folder / name
    path.write_text(xml)
    return path


def fresh_contacts(
    path: Path, joints: Iterable[str | int], q_rad: Iterable[Sequence[float]]
) -> npt.NDArray[np.bool_]:
    """The reference collision check, independent of hdplan: a fresh model from the
    MJCF file, the other joints at keyframe ``start``, mj_kinematics + mj_collision
    per row of joint values [rad]. True where MuJoCo reports a contact.

    joints: The planned joints, by name or id.
    """
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("start").id)
    adr = [m.joint(j).qposadr[0] for j in joints]
    out = []
    for q in q_rad:
        d.qpos[adr] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        out.append(d.ncon > 0)
    return np.array(out, dtype=bool)
