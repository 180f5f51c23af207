<!--
  The 6-joint problem: the arm's tool starts down in a tray on the left of a wall
  (start) and must reach down into a tray on its right (goal), the wall between
  them and a beam above the wall. Start and goal differ in all six joints, and the
  straight joint-space line between them drives the arm through the wall: the
  planner must lift the arm over the wall, under the beam, turning the wrist.
-->
<mujoco model="arm6 wall scene">
  <include file="robot.xml"/>

  <statistic center="0.4 0 0.4" extent="1.4"/>

  <visual>
    <global offwidth="1280" offheight="960" azimuth="150" elevation="-25"/>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.35 0.35 0.35" specular="0 0 0"/>
    <quality shadowsize="1024"/>
    <rgba haze="0.15 0.25 0.35 1"/>
  </visual>

  <asset>
    <texture name="skybox" type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0"
             width="32" height="32"/>
    <texture name="groundplane" type="2d" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4"
             rgb2="0.1 0.2 0.3" markrgb="0.8 0.8 0.8" width="64" height="64"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="4 4"/>
    <material name="wall" rgba="0.62 0.46 0.30 1"/>
    <material name="tray" rgba="0.25 0.55 0.35 1"/>
    <material name="steel" rgba="0.55 0.58 0.62 1"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 3" dir="0 0 -1" directional="true" diffuse="0.6 0.6 0.6"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="groundplane"/>
    <camera name="overview" pos="1.9 1.2 1.3" xyaxes="-0.53 0.85 0 -0.35 -0.22 0.91" fovy="55"/>

    <body name="wall">
      <geom name="wall_board" type="box" size="0.25 0.02 0.22" pos="0.6 0 0.22" material="wall"/>
    </body>
    <body name="beam">
      <geom name="beam_post" type="box" size="0.03 0.03 0.5" pos="1.0 0 0.5" material="steel"/>
      <geom name="beam_bar" type="box" size="0.3 0.03 0.03" pos="0.72 0 0.97" material="steel"/>
    </body>
    <body name="tray_left" pos="0.55 0.3 0">
      <geom name="tray_left_bottom" type="box" size="0.12 0.1 0.01" pos="0 0 0.01" material="tray"/>
      <geom name="tray_left_rim_far" type="box" size="0.01 0.1 0.05" pos="0.13 0 0.05"
            material="tray"/>
      <geom name="tray_left_rim_near" type="box" size="0.01 0.1 0.05" pos="-0.13 0 0.05"
            material="tray"/>
    </body>
    <body name="tray_right" pos="0.55 -0.3 0">
      <geom name="tray_right_bottom" type="box" size="0.12 0.1 0.01" pos="0 0 0.01"
            material="tray"/>
      <geom name="tray_right_rim_far" type="box" size="0.01 0.1 0.05" pos="0.13 0 0.05"
            material="tray"/>
      <geom name="tray_right_rim_near" type="box" size="0.01 0.1 0.05" pos="-0.13 0 0.05"
            material="tray"/>
    </body>
  </worldbody>

  <!-- Degrees: start (18, -74, 109, -130, -89, -1), goal (-36, -62, 99, -150, -70, -104).
       Chosen by scripts/find_keyframes.py (seed 0), next to the poses of before issue #24,
       so that their cells at the default resolution (l = 7, 5.6 deg per joint) certify as
       Free with 5 mm to spare, with three planning joints and with all six
       (certified cells, docs/certified.md). -->
  <keyframe>
    <key name="start" qpos="0.314159 -1.29154 1.90241 -2.26893 -1.55334 -0.0174533"/>
    <key name="goal" qpos="-0.628319 -1.0821 1.72788 -2.61799 -1.22173 -1.81514"/>
  </keyframe>
</mujoco>
