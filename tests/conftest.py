"""Shared test set-up.

MuJoCo fixes its OpenGL back end when it is first imported, and pytest imports the
test modules in alphabetical order: choose the back end (EGL, else OSMesa) before
any test module imports mujoco, so that in-process rendering tests can run.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest

import hdplan.render
from hdplan.errors import RenderError
from hdplan.targets import benchmarks_dir

with contextlib.suppress(RenderError):
    hdplan.render.select_backend()

# No test's command is served by a warm worker the user may have started (tests of the
# worker start their own, in their own folder: tests/test_worker.py).
os.environ["HDPLAN_WORKER"] = "0"

import mujoco

REPO = Path(__file__).resolve().parents[1]
MODELS = REPO / "models"
# The Moving AI maps: shipped under models/maps/movingai/, or $HDPLAN_BENCHMARKS.
BENCHMARKS = benchmarks_dir()
# The shipped scenes: every MJCF scene, the default one, the one with no path.
SCENES = sorted(MODELS.glob("**/scene*.xml"))
DEFAULT_SCENE = MODELS / "hd_arm" / "scene.xml"
NO_PATH_SCENE = MODELS / "hd_arm" / "scene_ring.xml"


@pytest.fixture(scope="session")
def gl() -> str:
    """The rendering back end; skip (or fail, when CI requires one) if none works."""
    try:
        return hdplan.render.select_backend()
    except RenderError as err:
        if os.environ.get("HDPLAN_REQUIRE_BACKENDS"):
            pytest.fail(f"no rendering back end works: {err}")
        pytest.skip(f"no rendering back end works here: {err}")


# A three-joint arm beside a wall (planned: j1, j2; j3 held). {j1} is the first joint's
# range attribute: empty for an unlimited (continuous) hinge. Its "start" keyframe
# holds j3 at 0, so the "goal" keyframe (j3 = 1.5) collides only when j3 is held.
HELD_ARM = """
<mujoco model="held">
  <compiler angle="radian"/>
  <worldbody>
    <geom name="wall" type="box" size="0.05 1 1" pos="0.7 0 0.5"/>
    <body name="b1" pos="0 0 0.5">
      <joint name="j1" axis="0 0 1" {j1}/>
      <geom name="g1" type="capsule" fromto="0 0 0 0.3 0 0" size="0.03"/>
      <body name="b2" pos="0.3 0 0">
        <joint name="j2" axis="0 0 1" range="-3 3"/>
        <geom name="g2" type="capsule" fromto="0 0 0 0.2 0 0" size="0.03"/>
        <body name="b3" pos="0.2 0 0">
          <joint name="j3" axis="0 1 0" range="-2 2"/>
          <geom name="g3" type="capsule" fromto="0.03 0 0 0.3 0 0" size="0.03"/>
        </body>
      </body>
    </body>
  </worldbody>
  <keyframe>
    <key name="start" qpos="1.5 0 0"/>
    <key name="goal" qpos="0 0 1.5"/>
  </keyframe>
</mujoco>
"""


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


def result_fields(r: Any) -> dict[str, Any]:
    """Every field of a PlanResult but its times (wall, startup: compiling or loading
    kernels, refine): what identical runs share (:meth:`hdplan.PlanResult.outcome`)."""
    return dict(r.outcome())


def identity_problem(
    seed: int, shape: tuple[int, ...]
) -> tuple[npt.NDArray[np.bool_], tuple[int, ...], tuple[int, ...]]:
    """A seeded random map with Free start and goal far apart; every 5th is walled
    across the middle (no path). For the tests that compare two paths of one planner."""
    rng = np.random.default_rng(seed)
    density = rng.choice([0.15, 0.3, 0.45])
    occ = rng.random(shape) < density
    if seed % 5 == 0:
        wall = [slice(None)] * len(shape)
        wall[0] = slice(shape[0] // 2, shape[0] // 2 + 1)
        occ[tuple(wall)] = True
    start = tuple(int(rng.integers(0, n // 4 + 1)) for n in shape)
    goal = tuple(int(n - 1 - rng.integers(0, n // 4 + 1)) for n in shape)
    occ[start] = occ[goal] = False
    return occ, start, goal
