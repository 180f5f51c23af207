"""Scene loading: joints, ranges, keyframes, cells, collision checks and their errors."""

from __future__ import annotations

import math
import os
import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest

from conftest import DEFAULT_SCENE, MODELS, SCENES, write_mjcf
from hdplan.errors import InvalidOption, InvalidProblem, SceneError, UnknownName
from hdplan.mujoco.scene import Scene

# A 6-hinge arm on a post, with a wall it reaches when its first joint turns.
SIX_HINGES = """
<mujoco model="six">
  <compiler angle="radian" boundmass="0.01" boundinertia="1e-4"/>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 0.05"/>
    <geom name="wall" type="box" size="0.05 1 1" pos="0.6 0 1"/>
    <body name="b1" pos="0 0 0.5">
      <joint name="j1" axis="0 0 1" range="-3 3"/>
      <geom name="g1" type="capsule" fromto="0 0 0 0.3 0 0" size="0.03"/>
      <body name="b2" pos="0.3 0 0">
        <joint name="j2" axis="0 1 0" range="-1.5 1.5"/>
        <geom name="g2" type="capsule" fromto="0 0 0 0.2 0 0" size="0.03"/>
        <body name="b3" pos="0.2 0 0">
          <joint name="j3" axis="0 1 0" range="-1.5 1.5"/>
          <body name="b4">
            <joint name="j4" axis="1 0 0" range="-1 1"/>
            <body name="b5">
              <joint name="j5" axis="0 1 0" range="-1 1"/>
              <body name="b6">
                <joint name="j6" axis="1 0 0" range="-1 1"/>
                <geom name="tip" type="capsule" fromto="0.08 0 0 0.2 0 0" size="0.03"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <keyframe>
    <key name="start" qpos="1.5 0 0 0 0 0"/>
    <key name="bent" qpos="1.5 0 0 0 1 0"/>
    <key name="straight" qpos="0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
"""

# A hinged sphere of radius 0.1 whose centre is 0.2 + 0.1 + gap from a box face.
SPHERE_NEAR_BOX = """
<mujoco>
  <compiler angle="radian" boundmass="0.01" boundinertia="1e-4"/>
  <worldbody>
    <geom name="box" type="box" size="0.1 0.1 0.1" pos="0.4 0 1" {box_attrs}/>
    <body name="arm" pos="0 0 1">
      <joint name="a" axis="0 0 1" range="-1 1"/>
      <joint name="b" axis="0 1 0" range="-1 1"/>
      <geom name="ball" type="sphere" size="0.1" pos="{x} 0 0"/>
    </body>
  </worldbody>
</mujoco>
"""


def near_box(tmp_path: Path, gap: float, box_attrs: str = "") -> Scene:
    path = write_mjcf(tmp_path, SPHERE_NEAR_BOX.format(x=0.2 - gap, box_attrs=box_attrs))
    return Scene.from_file(path, joints=["a", "b"])


# -- the shipped scenes ----------------------------------------------------------------


def test_scenes_are_shipped() -> None:
    names = {p.name for p in SCENES}
    assert {"scene.xml", "scene_mesh.xml", "scene_ring.xml"} <= names
    assert len(SCENES) >= 3


# The joints each shipped model plans: all of its hinges.
MODEL_JOINTS = {
    "hd_arm": ("base_yaw", "shoulder_pitch", "elbow_pitch"),
    "arm6": ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3"),
}


@pytest.mark.parametrize("path", SCENES, ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_shipped_scene(path: Path) -> None:
    scene = Scene.from_file(path, joints="all")
    assert scene.name == path.stem
    assert scene.path == path
    assert isinstance(scene.model, mujoco.MjModel)
    assert scene.joint_names == MODEL_JOINTS[path.parent.name]
    assert scene.ranges.shape == (len(scene.joint_names), 2)
    assert np.all(scene.ranges[:, 0] < scene.ranges[:, 1])
    assert {"home", "start", "goal"} <= set(scene.keyframe_names)
    assert scene.hold == "start"
    assert mujoco.mj_name2id(scene.model, mujoco.mjtObj.mjOBJ_CAMERA, "overview") >= 0
    assert scene.model.vis.global_.offwidth == 1280
    assert scene.model.vis.global_.offheight == 960
    for what in ("start", "goal"):
        q = scene.keyframe(what)
        scene.check_free(q, what=what)
        # the planners' cell centres are free too, at every resolution the tests use
        for resolution in (5, 6, 7):
            cell = scene.cell(q, resolution)
            assert not scene.in_collision(scene.config(cell, resolution)), (what, resolution)


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.stem)
def test_every_element_named(path: Path) -> None:
    m = Scene.from_file(path).model
    kinds = {
        "body": (m.nbody, mujoco.mjtObj.mjOBJ_BODY),
        "joint": (m.njnt, mujoco.mjtObj.mjOBJ_JOINT),
        "geom": (m.ngeom, mujoco.mjtObj.mjOBJ_GEOM),
        "camera": (m.ncam, mujoco.mjtObj.mjOBJ_CAMERA),
        "light": (m.nlight, mujoco.mjtObj.mjOBJ_LIGHT),
        "key": (m.nkey, mujoco.mjtObj.mjOBJ_KEY),
    }
    for kind, (n, obj) in kinds.items():
        first = 1 if kind == "body" else 0  # the world body
        unnamed = [i for i in range(first, n) if not mujoco.mj_id2name(m, obj, i)]
        assert not unnamed, f"unnamed {kind}s {unnamed} in {path.name}"


@pytest.mark.parametrize("path", SCENES, ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_arm_classes(path: Path) -> None:
    m = Scene.from_file(path).model
    arm_bodies = {int(m.jnt_bodyid[j]) for j in range(m.njnt)}  # the moving links
    assert len(arm_bodies) == m.njnt
    for g in range(m.ngeom):
        if m.geom_bodyid[g] not in arm_bodies:
            continue
        if m.geom_group[g] == 2:
            assert m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0
        else:
            assert m.geom_group[g] == 3 and m.geom_contype[g] == 1


def test_default_scene_is_a_real_problem() -> None:
    scene = Scene.from_file(DEFAULT_SCENE)
    start, goal = scene.keyframe("start"), scene.keyframe("goal")
    line = np.linspace(start, goal, 400)
    assert scene.in_collision_many(line).any(), "the straight joint-space line must collide"


def test_floor_is_an_obstacle() -> None:
    scene = Scene.from_file(DEFAULT_SCENE)
    # home (upright) is free; the arm swung down to the floor is not
    assert not scene.in_collision(scene.keyframe("home"))
    assert any("floor" in pair for pair in scene.colliding_geoms([-1.5, 2.0, 1.0]))


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.stem)
def test_loads_from_any_directory(
    path: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    a = Scene.from_file(path)
    b = Scene.from_file(os.path.relpath(path, tmp_path))
    assert a.model.ngeom == b.model.ngeom
    assert a.collision_model_bytes() == b.collision_model_bytes()


def test_mesh_scene_uses_shipped_stl() -> None:
    scene = Scene.from_file(MODELS / "hd_arm" / "scene_mesh.xml")
    m = scene.model
    assert m.nmesh >= 1
    meshes = [g for g in range(m.ngeom) if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH]
    assert meshes and all(m.geom_contype[g] for g in meshes)
    for stl in ("boulder.stl", "crystal.stl"):
        assert (MODELS / "hd_arm" / "assets" / stl).is_file()
    start, goal = scene.keyframe("start"), scene.keyframe("goal")
    hits = {
        p for q in np.linspace(start, goal, 200) for pair in scene.colliding_geoms(q) for p in pair
    }
    assert "boulder" in hits, "the straight line must run through the mesh boulder"


# -- joints, ranges, keyframes ---------------------------------------------------------


def test_plans_first_three_of_six_hinges(tmp_path: Path) -> None:
    scene = Scene.from_file(write_mjcf(tmp_path, SIX_HINGES))
    assert scene.joint_names == ("j1", "j2", "j3")
    np.testing.assert_allclose(scene.ranges, [[-3.0, 3.0], [-1.5, 1.5], [-1.5, 1.5]])
    assert scene.hold == "start"
    np.testing.assert_allclose(scene.qpos([0.1, 0.2, 0.3]), [0.1, 0.2, 0.3, 0, 0, 0])
    world = scene.world(3)
    assert world.shape == (8, 8, 8)
    # j1 = 0 points the arm at the wall
    assert scene.in_collision([0.0, 0.0, 0.0])
    assert not scene.in_collision([1.5, 0.0, 0.0])


def test_hold_keyframe_holds_unplanned_joints(tmp_path: Path) -> None:
    path = write_mjcf(tmp_path, SIX_HINGES)
    straight = Scene.from_file(path, hold="straight")
    bent = Scene.from_file(path, hold="bent")
    np.testing.assert_allclose(bent.qpos([0, 0, 0]), [0, 0, 0, 0, 1, 0])
    np.testing.assert_allclose(straight.qpos([0.5, 0, 0]), [0.5, 0, 0, 0, 0, 0])
    # planning j4..j6 instead, holding j1..j3 at "start"
    tail = Scene.from_file(path, joints=["j4", "j5", "j6"])
    np.testing.assert_allclose(tail.qpos([0.1, 0.2, 0.3]), [1.5, 0, 0, 0.1, 0.2, 0.3])
    np.testing.assert_allclose(tail.keyframe("bent"), [0, 1, 0])


def test_no_start_keyframe_holds_qpos0(tmp_path: Path) -> None:
    xml = SIX_HINGES.replace('<key name="start" qpos="1.5 0 0 0 0 0"/>', "")
    scene = Scene.from_file(write_mjcf(tmp_path, xml))
    assert scene.hold is None
    np.testing.assert_allclose(scene.hold_qpos, np.zeros(6))


def test_joints_by_number_and_order(tmp_path: Path) -> None:
    path = write_mjcf(tmp_path, SIX_HINGES)
    assert Scene.from_file(path, joints=4).joint_names == ("j1", "j2", "j3", "j4")
    assert Scene.from_file(path, joints=["j3", "j1"]).joint_names == ("j3", "j1")


def test_ranges_override(tmp_path: Path) -> None:
    path = write_mjcf(tmp_path, SIX_HINGES)
    a = Scene.from_file(path, ranges_rad={"j2": (-1.0, 0.5)})
    np.testing.assert_allclose(a.ranges, [[-3.0, 3.0], [-1.0, 0.5], [-1.5, 1.5]])
    b = Scene.from_file(path, ranges_rad=[[-1, 1], [-1, 1], [-1, 1]])
    np.testing.assert_allclose(b.ranges, np.tile([-1.0, 1.0], (3, 1)))
    with pytest.raises(SceneError, match=r"ranges_rad must be \(3, 2\)"):
        Scene.from_file(path, ranges_rad=[[-1, 1]])
    with pytest.raises(SceneError, match="low < high"):
        Scene.from_file(path, ranges_rad={"j1": (1.0, -1.0)})
    with pytest.raises(UnknownName, match="unknown planning joint 'j9'"):
        Scene.from_file(path, ranges_rad={"j9": (0.0, 1.0)})


def test_keyframe_values(tmp_path: Path) -> None:
    scene = Scene.from_file(write_mjcf(tmp_path, SIX_HINGES))
    np.testing.assert_allclose(scene.keyframe("start"), [1.5, 0, 0])
    assert scene.keyframe("start").shape == (3,)


# -- cells -----------------------------------------------------------------------------


def test_cell_centres() -> None:
    scene = Scene.from_file(DEFAULT_SCENE)
    lo, hi = scene.ranges[:, 0], scene.ranges[:, 1]
    for resolution in (1, 3, 7):
        n = 2**resolution
        delta = (hi - lo) / n
        np.testing.assert_allclose(scene.cell_size(resolution), delta)
        for cell in [(0, 0, 0), (n - 1, n // 2, 1), (n - 1, n - 1, n - 1)]:
            q = scene.config(cell, resolution)
            np.testing.assert_allclose(q, lo + (np.array(cell) + 0.5) * delta)
            assert scene.cell(q, resolution) == cell
        # the range limits belong to the first and last cells
        assert scene.cell(lo, resolution) == (0, 0, 0)
        assert scene.cell(hi, resolution) == (n - 1,) * 3
    cells = np.array([[0, 1, 2], [3, 2, 1]])
    np.testing.assert_allclose(scene.configs(cells, 2), [scene.config(c, 2) for c in cells])


def test_cell_outside_range() -> None:
    scene = Scene.from_file(DEFAULT_SCENE)
    with pytest.raises(
        InvalidProblem, match=r"elbow_pitch = 171\.89 deg not in \[-148\.97, 148\.97\] deg"
    ):
        scene.cell([0.0, 0.0, 3.0], 5, what="goal")
    with pytest.raises(InvalidProblem, match="goal is outside the joint range"):
        scene.cell([0.0, 0.0, 3.0], 5, what="goal")
    with pytest.raises(ValueError, match=r"\(3,\) float \[rad\]"):
        scene.cell([0.0, 0.0], 5)
    with pytest.raises(InvalidOption, match="resolution must be in"):
        scene.cell([0.0, 0.0, 0.0], 0)
    with pytest.raises(ValueError, match="in the grid"):
        scene.config((0, 0, 32), 5)


def test_parse_config() -> None:
    scene = Scene.from_file(DEFAULT_SCENE)
    np.testing.assert_allclose(scene.parse_config("goal"), scene.keyframe("goal"))
    np.testing.assert_allclose(scene.parse_config("-90, 45,30"), np.radians([-90, 45, 30]))
    np.testing.assert_allclose(scene.parse_config([10, 20, 30]), np.radians([10, 20, 30]))
    with pytest.raises(InvalidProblem, match="needs 3 joint values in degrees"):
        scene.parse_config("10, 20")
    with pytest.raises(UnknownName, match=r"'nowhere'.*'goal', 'home', 'start'"):
        scene.parse_config("nowhere", what="goal")
    with pytest.raises(
        InvalidProblem, match=r"start is outside the joint range.*shoulder_pitch = 120\.00 deg"
    ):
        scene.parse_config("0, 120, 0")
    assert scene.parse_cell("start", 6) == scene.cell(scene.keyframe("start"), 6)
    with pytest.raises(InvalidProblem, match=r"goal .* is in collision"):
        scene.parse_cell("0, 110, 60", 6, what="goal")


# -- collisions ------------------------------------------------------------------------


def test_colliding_geoms_and_check_free(tmp_path: Path) -> None:
    scene = near_box(tmp_path, gap=-0.01)  # 1 cm penetration
    assert scene.in_collision([0.0, 0.0])
    assert [sorted(pair) for pair in scene.colliding_geoms([0.0, 0.0])] == [["ball", "box"]]
    with pytest.raises(
        InvalidProblem, match=r"start \(0\.00, 0\.00 deg\) is in collision.*ball with box"
    ):
        scene.check_free([0.0, 0.0])
    assert not scene.in_collision([1.0, 0.0])
    assert scene.colliding_geoms([1.0, 0.0]) == []
    scene.check_free([1.0, 0.0])


def test_margin(tmp_path: Path) -> None:
    gap = 0.01
    assert not near_box(tmp_path, gap).in_collision([0.0, 0.0])
    path = tmp_path / "model.xml"
    assert Scene.from_file(path, joints=["a", "b"], margin=0.02).in_collision([0.0, 0.0])
    assert not Scene.from_file(path, joints=["a", "b"], margin=0.005).in_collision([0.0, 0.0])
    # the MJCF's own margin does not change what counts as a collision
    scene = near_box(tmp_path, gap, box_attrs='margin="0.05"')
    assert not scene.in_collision([0.0, 0.0])
    assert scene.model.geom_margin.max() == pytest.approx(0.05)  # the caller's model is untouched
    with pytest.raises(InvalidOption, match="margin must be a finite distance >= 0"):
        Scene.from_file(path, joints=["a", "b"], margin=-1.0)


def test_touching_counts(tmp_path: Path) -> None:
    assert near_box(tmp_path, gap=-1e-6).in_collision([0.0, 0.0])
    assert not near_box(tmp_path, gap=1e-6).in_collision([0.0, 0.0])


def test_constraint_flag_is_ignored_contact_flag_refused(tmp_path: Path) -> None:
    xml = SPHERE_NEAR_BOX.format(x=0.21, box_attrs="")
    off = xml.replace("<worldbody>", '<option><flag constraint="disable"/></option><worldbody>')
    scene = Scene.from_file(write_mjcf(tmp_path, off), joints=["a", "b"])
    assert scene.in_collision([0.0, 0.0])
    no_contact = xml.replace("<worldbody>", '<option><flag contact="disable"/></option><worldbody>')
    with pytest.raises(SceneError, match="disables contacts"):
        Scene.from_file(write_mjcf(tmp_path, no_contact), joints=["a", "b"])


def test_excluded_and_parent_child_contacts_do_not_count() -> None:
    scene = Scene.from_file(DEFAULT_SCENE)
    # upright: the base sits on the pedestal (excluded) and the upper arm in the base
    # (parent and child): no contact is reported
    assert scene.colliding_geoms(scene.keyframe("home")) == []


# -- errors ------------------------------------------------------------------------------


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(SceneError, match=r"scene file .*nope\.xml' does not exist"):
        Scene.from_file(tmp_path / "nope.xml")
    with pytest.raises(SceneError, match="is a directory"):
        Scene.from_file(tmp_path)


def test_invalid_mjcf(tmp_path: Path) -> None:
    path = write_mjcf(
        tmp_path, "<mujoco><worldbody><geom type='sphere'/></worldbody>", "broken.xml"
    )
    with pytest.raises(SceneError, match=r"MuJoCo cannot load the MJCF file .*broken\.xml.*XML"):
        Scene.from_file(path)
    path = write_mjcf(tmp_path, "<mujoco><bogus/></mujoco>", "bogus.xml")
    with pytest.raises(SceneError, match=r"element 'bogus', line 1\); fix the XML") as e:
        Scene.from_file(path)
    assert "\n" not in str(e.value)  # MuJoCo's lines, joined into one


def test_missing_include(tmp_path: Path) -> None:
    shutil.copy(DEFAULT_SCENE, tmp_path / "scene.xml")  # without robot.xml next to it
    with pytest.raises(SceneError, match=r"(?s)robot\.xml.*relative to the scene file"):
        Scene.from_file(tmp_path / "scene.xml")


def test_too_few_hinges(tmp_path: Path) -> None:
    """The default is the first min(3, number of hinges) hinges; fewer than 2 is refused."""
    path = write_mjcf(tmp_path, SPHERE_NEAR_BOX.format(x=0.1, box_attrs=""))
    assert Scene.from_file(path).joint_names == ("a", "b")
    with pytest.raises(SceneError, match=r"has 2 hinge joint\(s\) \('a', 'b'\) but 3 are asked"):
        Scene.from_file(path, joints=3)
    one = SPHERE_NEAR_BOX.format(x=0.1, box_attrs="").replace('name="a"', 'name="a" type="slide"')
    with pytest.raises(SceneError, match=r"has 1 hinge joint\(s\) \('b'\); planning needs"):
        Scene.from_file(write_mjcf(tmp_path, one, "one.xml"))
    with pytest.raises(SceneError, match="but 7 are asked"):
        Scene.from_file(write_mjcf(tmp_path, SIX_HINGES, "six.xml"), joints=7)


def test_unknown_joint(tmp_path: Path) -> None:
    path = write_mjcf(tmp_path, SIX_HINGES)
    with pytest.raises(UnknownName, match=r"unknown joint 'elbow'; known joints: 'j1', 'j2', 'j3'"):
        Scene.from_file(path, joints=["j1", "elbow"])
    with pytest.raises(SceneError, match="--joints names a joint twice: j1,j1"):
        Scene.from_file(path, joints=["j1", "j1"])
    with pytest.raises(SceneError, match="sequence of joint names"):
        Scene.from_file(path, joints="j1")
    # A single misspelt joint: its name is the error, not the count.
    with pytest.raises(UnknownName, match=r"unknown joint 'nope'; known joints: 'j1'"):
        Scene.from_file(path, joints=["nope"])
    with pytest.raises(SceneError, match=r"at least 2 joints, got --joints j2; the hinges"):
        Scene.from_file(path, joints=["j2"])


def test_slide_joint_refused(tmp_path: Path) -> None:
    xml = SIX_HINGES.replace(
        '<joint name="j4" axis="1 0 0"', '<joint name="j4" type="slide" axis="1 0 0"'
    )
    with pytest.raises(SceneError, match=r"'j4' .* is a slide joint; only hinge joints"):
        Scene.from_file(write_mjcf(tmp_path, xml), joints=["j1", "j4"])


def test_unlimited_joint_is_a_circle_unless_given_a_range(tmp_path: Path) -> None:
    """An unlimited hinge is continuous: [-pi, pi), circular; a ranges_rad override makes a line."""
    xml = SIX_HINGES.replace(
        '<joint name="j2" axis="0 1 0" range="-1.5 1.5"/>', '<joint name="j2" axis="0 1 0"/>'
    )
    path = write_mjcf(tmp_path, xml)
    scene = Scene.from_file(path)
    np.testing.assert_allclose(scene.ranges[1], [-math.pi, math.pi])
    assert scene.periodic == (False, True, False)
    assert scene.world(4).periodic == (False, True, False)
    scene = Scene.from_file(path, ranges_rad={"j2": (-math.pi / 2, math.pi / 2)})
    np.testing.assert_allclose(scene.ranges[1], [-math.pi / 2, math.pi / 2])
    assert scene.periodic == (False, False, False)


def test_unknown_keyframe(tmp_path: Path) -> None:
    path = write_mjcf(tmp_path, SIX_HINGES)
    with pytest.raises(
        UnknownName, match=r"unknown keyframe 'home'; known keyframes: 'bent', 'start', 'straight'"
    ):
        Scene.from_file(path, hold="home")
    with pytest.raises(UnknownName, match="unknown keyframe 'goal'"):
        Scene.from_file(path).keyframe("goal")


def test_start_in_collision_names_geoms(tmp_path: Path) -> None:
    scene = Scene.from_file(write_mjcf(tmp_path, SIX_HINGES))
    with pytest.raises(InvalidProblem, match=r"goal .* is in collision in scene 'model'.*wall"):
        scene.check_free([0.0, 0.0, 0.0], what="goal")
    with pytest.raises(InvalidProblem, match="outside the joint range"):
        scene.check_free([0.0, 2.0, 0.0])
