"""Menagerie-style robots for the tests, built into a folder: nothing is downloaded.

Each robot is laid out as mujoco_menagerie lays out its arms: a robot file that the
scene ``<include>``s, ``visual`` mesh geoms (class ``visual``: group 2, contype =
conaffinity = 0; the meshes are OBJ files written beside it) and ``collision``
geoms in group 3 (capsules, and one convex mesh), a base body welded to the world
(no joint: MuJoCo's parent filter exempts the world, so the first link collides
with the base unless they are apart or excluded), every element named, keyframes
``home``, ``start`` and ``goal``. The scene adds a floor and a post between the
start and the goal: the straight joint-space motion from one to the other hits the
post.

- :func:`ur5e_scene`: six joints with arm6's (a UR5e's) kinematics and link sizes.
  Planned with its first three joints, the wrist is held, and its wrist links
  (wrist_1 with wrist_3, forearm with wrist_2) meet with no ``<exclude>``: they
  never move relative to each other. The shoulder sits 12.5 mm above the base.
- :func:`panda_scene`: seven joints with a Franka Panda's kinematics (Menagerie's
  panda.xml layout of bodies and axes), link capsules of its sizes.
  ``exclude_base=False`` leaves out the base-link1 ``<exclude>``: link1's capsule
  reaches into the base, so the arm collides in every pose (as a Kinova Gen3 as
  shipped does), which the refusal must explain.

Angles are radians, lengths metres.
"""

from __future__ import annotations

import math
from pathlib import Path

# -- meshes -----------------------------------------------------------------------------


def cylinder_obj(radius: float, half_length: float, sides: int = 12) -> str:
    """A closed prism about z (a convex OBJ): the visual meshes' shape."""
    lines = []
    for z in (-half_length, half_length):
        for k in range(sides):
            a = 2 * math.pi * k / sides
            lines.append(f"v {radius * math.cos(a):.6f} {radius * math.sin(a):.6f} {z:.6f}")
    for k in range(sides):
        a, b = k + 1, (k + 1) % sides + 1
        lines.append(f"f {a} {b} {b + sides} {a + sides}")
    lines.append("f " + " ".join(str(k + 1) for k in reversed(range(sides))))
    lines.append("f " + " ".join(str(k + 1 + sides) for k in range(sides)))
    return "\n".join(lines) + "\n"


def _write_meshes(folder: Path, meshes: dict[str, tuple[float, float]]) -> str:
    """Write each mesh as assets/<name>.obj; return the <asset> entries."""
    assets = folder / "assets"
    assets.mkdir(parents=True, exist_ok=True)
    out = []
    for name, (r, h) in meshes.items():
        (assets / f"{name}.obj").write_text(cylinder_obj(r, h))
        out.append(f'    <mesh name="{name}" file="{name}.obj"/>')
    return "\n".join(out)


def _visual(name: str, mesh: str, pos: str = "0 0 0", quat: str = "1 0 0 0") -> str:
    return f'<geom name="{name}_visual" class="visual" mesh="{mesh}" pos="{pos}" quat="{quat}"/>'


# Turns a mesh's z axis onto y (the wrist links lie along y).
_Z_TO_Y = "0.7071068 -0.7071068 0 0"


# -- a UR5e from arm6's kinematics --------------------------------------------------------

UR5E_ROBOT = """<mujoco model="ur5e">
  <compiler angle="radian" meshdir="assets" autolimits="true"/>
  <default>
    <default class="ur5e">
      <joint axis="0 1 0" range="-6.28319 6.28319" damping="1" armature="0.1"/>
      <default class="size3">
        <joint range="-3.1415 3.1415"/>
      </default>
      <default class="visual">
        <geom type="mesh" contype="0" conaffinity="0" group="2"/>
      </default>
      <default class="collision">
        <geom type="capsule" group="3"/>
      </default>
    </default>
  </default>
  <asset>
{assets}
  </asset>
  <worldbody>
    <body name="base" quat="1 0 0 0" childclass="ur5e">
      <inertial mass="4" pos="0 0 0" diaginertia="0.0044 0.0044 0.0072"/>
      {base_visual}
      <geom name="base_collision" class="collision" type="cylinder" size="0.075 0.045"
            pos="0 0 0.045"/>
      <body name="shoulder_link" pos="0 0 0.1625">
        <inertial mass="3.7" pos="0 0 0" diaginertia="0.0102675 0.0102675 0.00666"/>
        <joint name="shoulder_pan_joint" axis="0 0 1"/>
        {shoulder_visual}
        <geom name="shoulder_collision" class="collision" size="0.06"
              fromto="0 0 0 0 0 0.05"/>
        <body name="upper_arm_link" pos="0 0.138 0" quat="1 0 1 0">
          <inertial mass="8.393" pos="0 0 0.2125" diaginertia="0.133886 0.133886 0.0151074"/>
          <joint name="shoulder_lift_joint"/>
          {upper_arm_visual}
          <geom name="upper_arm_collision" class="collision" size="0.054"
                fromto="0 0 0.06 0 0 0.425"/>
          <body name="forearm_link" pos="0 -0.131 0.425">
            <inertial mass="2.275" pos="0 0 0.196" diaginertia="0.0311796 0.0311796 0.004095"/>
            <joint name="elbow_joint" class="size3"/>
            {forearm_visual}
            <geom name="forearm_collision" class="collision" size="0.038"
                  fromto="0 0 0.05 0 0 0.33"/>
            <body name="wrist_1_link" pos="0 0 0.392" quat="1 0 1 0">
              <inertial mass="1.219" pos="0 0.127 0" diaginertia="0.0025599 0.0025599 0.0021942"/>
              <joint name="wrist_1_joint"/>
              {wrist_1_visual}
              <geom name="wrist_1_collision" class="collision" size="0.04"
                    fromto="0 0.035 0 0 0.08 0"/>
              <body name="wrist_2_link" pos="0 0.127 0">
                <inertial mass="1.219" pos="0 0 0.1" diaginertia="0.0025599 0.0025599 0.0021942"/>
                <joint name="wrist_2_joint" axis="0 0 1"/>
                {wrist_2_visual}
                <geom name="wrist_2_collision" class="collision" size="0.04"
                      fromto="0 0 0.05 0 0 0.06"/>
                <body name="wrist_3_link" pos="0 0 0.1">
                  <inertial mass="0.1889" pos="0 0.0771683 0" quat="1 0 0 1"
                            diaginertia="0.000132134 9.90863e-05 9.90863e-05"/>
                  <joint name="wrist_3_joint"/>
                  {wrist_3_visual}
                  <geom name="wrist_3_collision" class="collision" type="mesh" mesh="flange"
                        pos="0 0.09 0" quat="{z_to_y}"/>
                  <site name="attachment_site" pos="0 0.1 0" quat="-1 1 0 0"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <keyframe>
    <key name="home" qpos="-1.5708 -1.5708 1.5708 -1.5708 -1.5708 0"/>
  </keyframe>
</mujoco>
"""

UR5E_MESHES = {
    "base": (0.075, 0.045),
    "shoulder": (0.06, 0.06),
    "upperarm": (0.054, 0.2125),
    "forearm": (0.04, 0.196),
    "wrist1": (0.04, 0.04),
    "wrist2": (0.04, 0.04),
    "wrist3": (0.035, 0.035),
    "flange": (0.03, 0.015),
}


def ur5e_robot(folder: Path) -> Path:
    """Write the UR5e-like robot file (and its meshes) into folder; return its path."""
    assets = _write_meshes(folder, UR5E_MESHES)
    xml = UR5E_ROBOT.format(
        assets=assets,
        z_to_y=_Z_TO_Y,
        base_visual=_visual("base", "base", "0 0 0.045"),
        shoulder_visual=_visual("shoulder", "shoulder"),
        upper_arm_visual=_visual("upper_arm", "upperarm", "0 0 0.2125"),
        forearm_visual=_visual("forearm", "forearm", "0 0 0.196"),
        wrist_1_visual=_visual("wrist_1", "wrist1", "0 0.08 0", _Z_TO_Y),
        wrist_2_visual=_visual("wrist_2", "wrist2", "0 0 0.05"),
        wrist_3_visual=_visual("wrist_3", "wrist3", "0 0.06 0", _Z_TO_Y),
    )
    path = folder / "ur5e.xml"
    path.write_text(xml)
    return path


SCENE = """<mujoco model="{name} scene">
  <include file="{robot}"/>
  <statistic center="0.3 0 0.4" extent="1.2"/>
  <visual>
    <global offwidth="640" offheight="480" azimuth="120" elevation="-20"/>
  </visual>
  <worldbody>
    <light name="top" pos="0 0 2" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" rgba="0.3 0.35 0.4 1"/>
    <body name="post">
      <geom name="post" type="cylinder" size="{post_r} {post_h}" pos="{post_x} 0 {post_h}"
            rgba="0.6 0.45 0.3 1"/>
    </body>
  </worldbody>
  <keyframe>
    <key name="start" qpos="{start}"/>
    <key name="goal" qpos="{goal}"/>
  </keyframe>
</mujoco>
"""

# The arm reaches forward over the floor; the pan joint swings it from +48 to -48 deg,
# through a 0.5 m post in front of it (the wrist held, pointing down).
UR5E_START = (0.84, -0.75, 1.2, -2.0, -1.5708, 0.0)
UR5E_GOAL = (-0.84, -0.75, 1.2, -2.0, -1.5708, 0.0)


def _qpos(q: tuple[float, ...]) -> str:
    return " ".join(f"{v:.6f}" for v in q)


def ur5e_scene(folder: Path) -> Path:
    """The UR5e-like arm's scene (robot file included), written into folder."""
    folder.mkdir(parents=True, exist_ok=True)
    robot = ur5e_robot(folder)
    path = folder / "scene.xml"
    xml = SCENE.format(name="ur5e", robot=robot.name, post_r=0.04, post_h=0.3, post_x=0.6,
                       start=_qpos(UR5E_START), goal=_qpos(UR5E_GOAL))  # fmt: skip
    path.write_text(xml)
    return path


# -- a Panda-like 7-joint arm --------------------------------------------------------------

PANDA_ROBOT = """<mujoco model="panda">
  <compiler angle="radian" meshdir="assets" autolimits="true"/>
  <default>
    <default class="panda">
      <joint armature="0.1" damping="1" axis="0 0 1" range="-2.8973 2.8973"/>
      <default class="visual">
        <geom type="mesh" contype="0" conaffinity="0" group="2"/>
      </default>
      <default class="collision">
        <geom type="capsule" group="3"/>
      </default>
    </default>
  </default>
  <asset>
{assets}
  </asset>
  <worldbody>
    <body name="link0" childclass="panda">
      <inertial mass="0.63" pos="-0.04 0 0.05" diaginertia="0.003 0.003 0.003"/>
      {link0_visual}
      <geom name="link0_collision" class="collision" type="cylinder" size="0.09 0.07"
            pos="-0.03 0 0.07"/>
      <body name="link1" pos="0 0 0.333">
        <inertial mass="4.97" pos="0 -0.03 -0.07" diaginertia="0.7 0.7 0.01"/>
        <joint name="joint1"/>
        {link1_visual}
        <geom name="link1_collision" class="collision" size="0.06"
              fromto="0 0 {link1_low} 0 0 -0.06"/>
        <body name="link2" quat="1 -1 0 0">
          <inertial mass="0.65" pos="0 -0.07 0.03" diaginertia="0.008 0.03 0.03"/>
          <joint name="joint2" range="-1.7628 1.7628"/>
          {link2_visual}
          <geom name="link2_collision" class="collision" size="0.06"
                fromto="0 -0.08 0 0 -0.2 0"/>
          <body name="link3" pos="0 -0.316 0" quat="1 1 0 0">
            <inertial mass="3.23" pos="0.04 0.03 -0.07" diaginertia="0.04 0.04 0.01"/>
            <joint name="joint3"/>
            {link3_visual}
            <geom name="link3_collision" class="collision" size="0.055"
                  fromto="0 0 -0.1 0 0 -0.07"/>
            <body name="link4" pos="0.0825 0 0" quat="1 1 0 0">
              <inertial mass="3.59" pos="-0.05 0.1 0.03" diaginertia="0.05 0.01 0.05"/>
              <joint name="joint4" range="-3.0718 -0.0698"/>
              {link4_visual}
              <geom name="link4_collision" class="collision" size="0.055"
                    fromto="-0.0825 0.09 0 -0.0825 0.2 0"/>
              <body name="link5" pos="-0.0825 0.384 0" quat="1 -1 0 0">
                <inertial mass="1.23" pos="0 0.04 -0.1" diaginertia="0.04 0.03 0.01"/>
                <joint name="joint5"/>
                {link5_visual}
                <geom name="link5_collision" class="collision" size="0.05"
                      fromto="0 0.06 -0.2 0 0.06 -0.12"/>
                <body name="link6" quat="1 1 0 0">
                  <inertial mass="1.67" pos="0.06 -0.01 0.01" diaginertia="0.002 0.004 0.005"/>
                  <joint name="joint6" range="-0.0175 3.7525"/>
                  {link6_visual}
                  <geom name="link6_collision" class="collision" size="0.045"
                        fromto="0.088 0 0.06 0.088 0 0.07"/>
                  <body name="link7" pos="0.088 0 0" quat="1 1 0 0">
                    <inertial mass="0.74" pos="0 0 0.08" diaginertia="0.01 0.01 0.01"/>
                    <joint name="joint7"/>
                    {link7_visual}
                    <geom name="link7_collision" class="collision" type="mesh" mesh="hand"
                          pos="0 0 0.16"/>
                    <site name="attachment_site" pos="0 0 0.2"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <contact>
{excludes}
  </contact>
  <keyframe>
    <key name="home" qpos="0 0 0 -1.57079 0 1.57079 -0.7853"/>
  </keyframe>
</mujoco>
"""

PANDA_MESHES = {
    "link0": (0.09, 0.07),
    "link1": (0.06, 0.1),
    "link2": (0.06, 0.06),
    "link3": (0.055, 0.08),
    "link4": (0.055, 0.06),
    "link5": (0.05, 0.1),
    "link6": (0.045, 0.04),
    "link7": (0.04, 0.03),
    "hand": (0.04, 0.03),
}

# Reaching forward, the pan joint swings the arm from +55 to -55 deg around a post.
PANDA_START = (0.96, 0.2, 0.0, -1.9, 0.0, 2.1, 0.785)
PANDA_GOAL = (-0.96, 0.2, 0.0, -1.9, 0.0, 2.1, 0.785)


def panda_robot(folder: Path, *, exclude_base: bool = True) -> Path:
    """Write the Panda-like robot file (and meshes) into folder; return its path.

    exclude_base: False reaches link1's capsule into the base and leaves out their
    ``<exclude>``: every pose collides (base and link1, the world's exemption from
    MuJoCo's parent filter).
    """
    assets = _write_meshes(folder, PANDA_MESHES)
    visuals = {
        f"link{k}_visual": _visual(f"link{k}", f"link{k}") for k in range(8)
    }  # fmt: skip
    exclude = '    <exclude name="link0_link1" body1="link0" body2="link1"/>'
    excludes = exclude if exclude_base else ""
    xml = PANDA_ROBOT.format(
        assets=assets, excludes=excludes, link1_low="-0.25" if exclude_base else "-0.2",
        **visuals,
    )  # fmt: skip
    name = "panda.xml" if exclude_base else "panda_as_shipped.xml"
    path = folder / name
    path.write_text(xml)
    return path


def panda_scene(folder: Path, *, exclude_base: bool = True) -> Path:
    """The Panda-like arm's scene (robot file included), written into folder."""
    folder.mkdir(parents=True, exist_ok=True)
    robot = panda_robot(folder, exclude_base=exclude_base)
    path = folder / ("scene.xml" if exclude_base else "scene_as_shipped.xml")
    xml = SCENE.format(name="panda", robot=robot.name, post_r=0.04, post_h=0.3, post_x=0.55,
                       start=_qpos(PANDA_START), goal=_qpos(PANDA_GOAL))  # fmt: skip
    path.write_text(xml)
    return path
