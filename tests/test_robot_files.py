"""Robot files as they come, in MuJoCo Menagerie's conventions: an ``<include>``d robot
whose visual meshes are in class ``visual`` (group 2, contype = conaffinity = 0) and
whose collision geoms are in group 3, and the same robot with its visual meshes
stripped. The fixtures are written here (small, self-contained)."""

from __future__ import annotations

import copy
import re
from pathlib import Path

import mujoco
import numpy as np
import pytest

import hdplan.render as hr
from hdplan import cli
from hdplan.mujoco.info import contacts_at_hold, describe_scene, never_tested_pairs
from hdplan.mujoco.scene import Scene
from hdplan.render.renderer import arm_geom_groups
from hdplan.targets import load_target

LONG = "shoulder_pan_joint_of_a_menagerie_style_arm"

# A cube mesh (OBJ), the visual meshes' shape.
CUBE_OBJ = """v -1 -1 -1
v 1 -1 -1
v 1 1 -1
v -1 1 -1
v -1 -1 1
v 1 -1 1
v 1 1 1
v -1 1 1
f 1 3 2
f 1 4 3
f 5 6 7
f 5 7 8
f 1 2 6
f 1 6 5
f 2 3 7
f 2 7 6
f 3 4 8
f 3 8 7
f 4 1 5
f 4 5 8
"""

# Menagerie style: classes under the robot's own default, meshes in assets/, the base
# welded to the world (no joint), qpos0 of the elbow (0) outside its range, a slide.
ROBOT_XML = """<mujoco model="toy_arm">
  <compiler angle="radian" meshdir="assets"/>
  <default>
    <default class="toy">
      <default class="visual">
        <geom type="mesh" contype="0" conaffinity="0" group="2" rgba="0.9 0.9 0.9 1"/>
      </default>
      <default class="collision">
        <geom group="3" rgba="0.5 0.5 0.5 1"/>
      </default>
    </default>
  </default>
  <asset>
    <mesh name="cube" file="cube.obj" scale="0.04 0.04 0.04"/>
  </asset>
  <worldbody>
    <body name="base" childclass="toy">
      {visual_base}
      <geom name="base_col" class="collision" type="cylinder" size="0.06 0.06" pos="0 0 0.06"/>
      <body name="link1" pos="0 0 0.12">
        <joint name="{long}" axis="0 0 1" range="-2.8 2.8"/>
        {visual_link1}
        <geom name="link1_col" class="collision" type="capsule" fromto="0 0 0.04 0 0 0.2"
              size="0.03"/>
        <body name="link2" pos="0 0 0.2">
          <joint name="shoulder" axis="0 1 0" range="-1.5 1.5"/>
          {visual_link2}
          <geom name="link2_col" class="collision" type="capsule" fromto="0 0 0 0.3 0 0"
                size="0.025"/>
          <body name="link3" pos="0.3 0 0">
            <joint name="elbow" axis="0 1 0" range="-3.0 -0.07"/>
            <geom name="link3_col" class="collision" type="capsule" fromto="0 0 0 0.25 0 0"
                  size="0.02"/>
            <body name="finger" pos="0.25 0 0">
              <joint name="finger_slide" type="slide" axis="1 0 0" range="0 0.04"/>
              <geom name="finger_col" class="collision" type="sphere" size="0.015"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <contact>
    <exclude body1="link2" body2="finger"/>
  </contact>
</mujoco>
"""

VISUALS = {
    "visual_base": '<geom class="visual" mesh="cube" pos="0 0 0.06"/>',
    "visual_link1": '<geom class="visual" mesh="cube" pos="0 0 0.1"/>',
    "visual_link2": '<geom class="visual" mesh="cube" pos="0.15 0 0"/>',
}

SCENE_XML = """<mujoco model="toy scene">
  <include file="robot.xml"/>
  <visual><global azimuth="120" elevation="-25"/></visual>
  <worldbody>
    <light pos="0 0 3"/>
    <geom name="floor" type="plane" size="2 2 0.1" rgba="0.2 0.3 0.8 1"/>
    <geom name="post" type="box" size="0.04 0.04 0.3" pos="0.5 0 0.3" rgba="0.6 0.6 0.6 1"/>
  </worldbody>
</mujoco>
"""


def write_robot(folder: Path, *, visuals: bool) -> Path:
    """A Menagerie-style scene.xml including robot.xml (with or without visual meshes)."""
    (folder / "assets").mkdir(parents=True, exist_ok=True)
    (folder / "assets" / "cube.obj").write_text(CUBE_OBJ)
    fill = VISUALS if visuals else dict.fromkeys(VISUALS, "")
    (folder / "robot.xml").write_text(ROBOT_XML.format(long=LONG, **fill))
    (folder / "scene.xml").write_text(SCENE_XML)
    return folder / "scene.xml"


@pytest.fixture(scope="module")
def with_visuals(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_robot(tmp_path_factory.mktemp("menagerie_style"), visuals=True)


@pytest.fixture(scope="module")
def stripped(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_robot(tmp_path_factory.mktemp("menagerie_stripped"), visuals=False)


# -- what is drawn ----------------------------------------------------------------------


def _arm_geoms_seen(path: Path) -> tuple[set[int], bool]:
    scene = Scene.from_file(path, joints=[LONG, "shoulder"])
    m = scene.model
    with hr.ArmRenderer(m, width=160, height=120, quality=False) as r:
        seg = r.render_segmentation(scene.hold_qpos)
        fallback = r.collision_fallback
    moving = np.asarray(m.body_weldid)[np.asarray(m.geom_bodyid)] != 0
    return {int(g) for g in np.unique(seg) if g >= 0 and moving[g]}, fallback


def test_visual_meshes_are_drawn_not_collision_geoms(gl: str, with_visuals: Path) -> None:
    seen, fallback = _arm_geoms_seen(with_visuals)
    m = mujoco.MjModel.from_xml_path(str(with_visuals))
    group = np.asarray(m.geom_group)
    assert not fallback and seen and all(group[g] == 2 for g in seen)
    assert arm_geom_groups(m) == ((2,), 2, False)
    target = load_target(with_visuals, joints=[LONG, "shoulder"], start="90,0", goal="60,20")
    assert not [w for w in target.warnings if "collision geom" in w]


def test_an_arm_without_visual_meshes_draws_its_collision_geoms(gl: str, stripped: Path) -> None:
    seen, fallback = _arm_geoms_seen(stripped)
    m = mujoco.MjModel.from_xml_path(str(stripped))
    assert fallback and seen and all(int(m.geom_group[g]) == 3 for g in seen)
    target = load_target(stripped, joints=[LONG, "shoulder"], start="90,0", goal="60,20")
    (w,) = [w for w in target.warnings if "collision geom" in w]
    assert "videos and strips draw its 4 collision geom(s) of group(s) 3 instead" in w
    assert "draw its 4 collision geom(s) of group(s) 3 instead" in describe_scene(
        stripped, joints=[LONG, "shoulder"]
    )
    # The strip shows the arm: its pixels differ from a picture of the scene without it.
    scene = target.scene
    traj = hr.trajectory_from_waypoints([[1.6, 0.0], [1.0, 0.3]], joint_speed=2.0, fps=10)
    image = hr.render_strip(scene, traj, width=160, height=120, quality=False)
    assert image.std() > 5.0


# -- the hold pose and the ranges -------------------------------------------------------


def test_a_held_joint_outside_its_range_is_named(with_visuals: Path) -> None:
    target = load_target(with_visuals, joints=[LONG, "shoulder"], start="90,0", goal="60,20")
    (w,) = [w for w in target.warnings if "outside its range" in w]
    assert w.startswith("joint 'elbow' is held at 0.0 deg, outside its range [-171.9, -4.0] deg")
    assert "qpos0" in w
    text = describe_scene(with_visuals, joints=[LONG, "shoulder"])
    assert "  warning: joint 'elbow' is held at 0.0 deg, outside its range" in text


def test_slide_ranges_print_in_metres_with_their_digits(with_visuals: Path) -> None:
    text = describe_scene(with_visuals, joints=[LONG, "shoulder"])
    (row,) = [s for s in text.splitlines() if s.strip().startswith("finger_slide")]
    assert "[0, 0.04] m" in row and "held" in row


def test_the_columns_align_for_any_name_length(with_visuals: Path) -> None:
    text = describe_scene(with_visuals, joints=[LONG, "shoulder"])
    lines = text.splitlines()
    head = lines.index(next(s for s in lines if s.strip().startswith("joint ")))
    table = lines[head : head + 5]  # the head and four joints
    for column in ("type", "range", "role"):
        at = table[0].index(column)
        for row in table[1:]:
            assert row[at - 2 : at] == "  " and row[at] != " ", (column, row)
    assert LONG in table[1]


def test_the_scenes_listing_aligns_long_names(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                             monkeypatch: pytest.MonkeyPatch) -> None:  # fmt: skip
    models = tmp_path / "models"
    write_robot(models / "a_robot_folder_with_a_rather_long_name", visuals=True)
    write_robot(models / "b", visuals=True)
    monkeypatch.setenv("HDPLAN_MODELS", str(models))
    assert cli.main(["scenes"]) == 0
    lines = capsys.readouterr().out.splitlines()
    paths = [s for s in lines if "scene.xml" in s]
    assert len(paths) == 2
    starts = {s.index("models/") if "models/" in s else s.index(str(models)) for s in paths}
    assert len(starts) == 1  # the paths start in one column
    keys = [s for s in lines if "keyframes:" in s]
    assert len({s.index("keyframes:") for s in keys}) == 1


def test_the_held_joints_line_is_true(with_visuals: Path) -> None:
    some = describe_scene(with_visuals, joints=[LONG, "shoulder"]).splitlines()[0]
    assert some.endswith("planning 2 joint(s), the others held at qpos0")
    every = describe_scene(with_visuals, joints=[LONG, "shoulder", "elbow"]).splitlines()[0]
    assert every.endswith("planning 3 joint(s), the others held at qpos0")
    path = with_visuals.parent / "two.xml"
    path.write_text(
        "<mujoco><worldbody><body><joint name='a' axis='0 0 1' range='-1 1'/>"
        "<geom size='.05'/><body pos='.3 0 0'><joint name='b' axis='0 0 1' range='-1 1'/>"
        "<geom size='.05'/></body></body></worldbody></mujoco>"
    )
    first = describe_scene(path, joints="all").splitlines()[0]
    assert "none held" in first and "held at keyframe 'start'" not in first


# -- what MuJoCo tests ------------------------------------------------------------------


def _tested_by_mujoco(m: mujoco.MjModel) -> set[tuple[str, str]]:
    """Reference: the pairs MuJoCo's collision pass tests, seen by giving every geom a
    margin of 10 m (every tested pair of these primitives then makes a contact)."""
    c = copy.copy(m)  # MjModel copies are deep
    c.geom_margin[:] = 10.0
    d = mujoco.MjData(c)
    mujoco.mj_kinematics(c, d)
    mujoco.mj_collision(c, d)
    names = [c.geom(g).name for g in range(c.ngeom)]
    return {tuple(sorted((names[a], names[b]))) for a, b in d.contact.geom[: d.ncon]}


def test_never_tested_pairs_are_those_mujoco_skips(with_visuals: Path) -> None:
    m = mujoco.MjModel.from_xml_path(str(with_visuals))
    never = never_tested_pairs(m)
    listed = {tuple(sorted(p)) for pairs in never.values() for p in pairs}
    tested = _tested_by_mujoco(m)
    collision = [m.geom(g).name for g in range(m.ngeom) if m.geom_contype[g]]
    moving = {m.geom(g).name for g in range(m.ngeom) if m.body_weldid[m.geom_bodyid[g]]}
    candidates = {
        tuple(sorted((a, b))) for i, a in enumerate(collision) for b in collision[i + 1 :]
        if a in moving or b in moving
    }  # fmt: skip
    assert listed == candidates - tested
    assert ("finger_col", "link2_col") in {tuple(sorted(p)) for p in never["excluded (<exclude>)"]}
    parent = {tuple(sorted(p)) for p in never["parent-filtered (parent and child)"]}
    assert ("link1_col", "link2_col") in parent
    # The world is exempt from the parent filter: the first link is tested against the
    # base welded to the world.
    assert ("base_col", "link1_col") in tested and ("base_col", "link1_col") not in listed


def test_scenes_shows_the_contacts_at_the_hold_pose(with_visuals: Path) -> None:
    text = describe_scene(with_visuals, joints=[LONG, "shoulder"])
    scene = Scene.from_file(with_visuals, joints=[LONG, "shoulder"])
    contacts = contacts_at_hold(scene)
    # At qpos0 the stretched arm's forearm passes through the post.
    assert {tuple(sorted(p)) for p in contacts} == {("finger_col", "post"), ("link3_col", "post")}
    (line,) = [s for s in text.splitlines() if "in contact at the hold pose" in s]
    assert re.search(r"link3_col-post|post-link3_col", line)
    d = mujoco.MjData(scene.model)
    mujoco.mj_forward(scene.model, d)  # plain MuJoCo at qpos0: the same contacts
    plain = {tuple(sorted((scene.model.geom(a).name, scene.model.geom(b).name)))
             for a, b in d.contact.geom[: d.ncon]}  # fmt: skip
    assert {tuple(sorted(p)) for p in contacts} == plain
