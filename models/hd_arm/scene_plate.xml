<!--
  A thin obstacle: a 2 mm steel plate stands on edge in the arm's way, radially
  (in the x-z plane, from 0.45 m to 1.1 m out and 0.9 m tall). The hand starts on
  one side of it (start, base_yaw -35 deg) and must reach the same pose on the other
  side (goal, +35 deg). The plate is thinner than a coarse cell's sweep: with cells
  classified at their centres (cells="centre") at 2^5 cells per joint, no cell centre
  along the straight yaw sweep touches it, so the planned motion cuts through it.
  With certified cells the arm must lift over the plate.
-->
<mujoco model="hd_arm thin plate scene">
  <include file="robot.xml"/>

  <statistic center="0.3 0 0.5" extent="1.6"/>

  <visual>
    <global offwidth="1280" offheight="960" azimuth="200" elevation="-20"/>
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
    <material name="steel" rgba="0.55 0.58 0.62 1"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 3" dir="0 0 -1" directional="true" diffuse="0.6 0.6 0.6"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="groundplane"/>
    <camera name="overview" pos="1.9 0.0 1.3" xyaxes="0 1 0 -0.45 0 0.89" fovy="50"/>

    <body name="plate" pos="0.775 0 0.45">
      <geom name="plate" type="box" size="0.325 0.001 0.45" material="steel"/>
    </body>
  </worldbody>

  <keyframe>
    <key name="start" qpos="-0.6109 1.1 0.9"/>
    <key name="goal" qpos="0.6109 1.1 0.9"/>
  </keyframe>
</mujoco>
