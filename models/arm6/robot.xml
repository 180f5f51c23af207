<!--
  arm6: a 6-R arm with the kinematics of a Universal Robots UR5e, written for hdplan
  from the published DH parameters (Universal Robots, "DH parameters for
  calculations of kinematics and dynamics"):

    joint          d [m]     a [m]     alpha
    shoulder_pan   0.1625    0         pi/2
    shoulder_lift  0        -0.425     0
    elbow          0        -0.3922    0
    wrist_1        0.1333    0         pi/2
    wrist_2        0.0997    0        -pi/2
    wrist_3        0.0996    0         0

  The bodies follow those lengths (shoulder 0.1625 m up; upper arm 0.425 m; forearm
  0.3922 m; wrist offsets 0.1333, 0.0997, 0.0996 m, the 0.1333 m split into the
  sideways shoulder and elbow offsets 0.138 - 0.131 + 0.127). Links collide as
  capsules of the real links' sizes (radii 0.06 m shoulder, 0.054 m upper arm,
  0.04 m forearm, 0.04 m wrists). Joint ranges are the UR5e's: +-2 pi, the elbow
  +-pi. A range of +-2 pi is wider than one turn: the joint cannot pass its limits,
  so its axis is a line, not a circle (see hdplan's README, "Real arms").

  Layout as in mujoco_menagerie: visual geoms (contype=0 conaffinity=0 group=2),
  collision geoms (group=3), every element named, a "home" keyframe. Angles in
  radians, lengths in metres. Neighbouring links that always touch at their joint
  are excluded from each other (<contact><exclude>); every other pair collides.
-->
<mujoco model="arm6">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.002"/>

  <default>
    <default class="arm6">
      <joint axis="0 1 0" range="-6.28319 6.28319" damping="1" armature="0.01"/>
      <default class="elbow">
        <joint range="-3.14159 3.14159"/>
      </default>
      <default class="visual">
        <geom type="capsule" contype="0" conaffinity="0" group="2"/>
      </default>
      <default class="collision">
        <geom type="capsule" group="3" contype="1" conaffinity="1"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="arm6_blue" rgba="0.42 0.60 0.80 1"/>
    <material name="arm6_grey" rgba="0.75 0.77 0.80 1"/>
    <material name="arm6_dark" rgba="0.15 0.15 0.17 1"/>
  </asset>

  <worldbody>
    <body name="base" childclass="arm6">
      <geom name="base_visual" class="visual" type="cylinder" size="0.075 0.045"
            pos="0 0 0.045" material="arm6_dark"/>
      <geom name="base_collision" class="collision" type="cylinder" size="0.075 0.045"
            pos="0 0 0.045"/>
      <body name="shoulder_link" pos="0 0 0.1625">
        <inertial pos="0 0 0" mass="3.7" diaginertia="0.0102675 0.0102675 0.00666"/>
        <joint name="shoulder_pan" axis="0 0 1"/>
        <geom name="shoulder_visual" class="visual" size="0.06" fromto="0 0 -0.07 0 0 0.05"
              material="arm6_grey"/>
        <geom name="shoulder_collision" class="collision" size="0.06"
              fromto="0 0 -0.07 0 0 0.05"/>
        <body name="upper_arm_link" pos="0 0.138 0" quat="1 0 1 0">
          <inertial pos="0 0 0.2125" mass="8.393" diaginertia="0.133886 0.133886 0.0151074"/>
          <joint name="shoulder_lift"/>
          <geom name="upper_arm_visual" class="visual" size="0.054" fromto="0 0 0 0 0 0.425"
                material="arm6_blue"/>
          <geom name="upper_arm_collision" class="collision" size="0.054"
                fromto="0 0 0 0 0 0.425"/>
          <body name="forearm_link" pos="0 -0.131 0.425">
            <inertial pos="0 0 0.196" mass="2.275" diaginertia="0.0311796 0.0311796 0.004095"/>
            <joint name="elbow" class="elbow"/>
            <geom name="forearm_visual" class="visual" size="0.04" fromto="0 0 0 0 0 0.3922"
                  material="arm6_grey"/>
            <geom name="forearm_collision" class="collision" size="0.04"
                  fromto="0 0 0 0 0 0.3922"/>
            <body name="wrist_1_link" pos="0 0 0.3922" quat="1 0 1 0">
              <inertial pos="0 0.127 0" mass="1.219" diaginertia="0.0025599 0.0025599 0.0021942"/>
              <joint name="wrist_1"/>
              <geom name="wrist_1_visual" class="visual" size="0.04" fromto="0 0.03 0 0 0.127 0"
                    material="arm6_blue"/>
              <geom name="wrist_1_collision" class="collision" size="0.04"
                    fromto="0 0.03 0 0 0.127 0"/>
              <body name="wrist_2_link" pos="0 0.127 0">
                <inertial pos="0 0 0.1" mass="1.219" diaginertia="0.0025599 0.0025599 0.0021942"/>
                <joint name="wrist_2" axis="0 0 1"/>
                <geom name="wrist_2_visual" class="visual" size="0.04" fromto="0 0 0.03 0 0 0.0997"
                      material="arm6_grey"/>
                <geom name="wrist_2_collision" class="collision" size="0.04"
                      fromto="0 0 0.03 0 0 0.0997"/>
                <body name="wrist_3_link" pos="0 0 0.0997">
                  <inertial pos="0 0.077 0" mass="0.1889" diaginertia="0.000132 0.000132 0.000192"/>
                  <joint name="wrist_3"/>
                  <geom name="wrist_3_visual" class="visual" size="0.035"
                        fromto="0 0.03 0 0 0.0996 0" material="arm6_dark"/>
                  <geom name="wrist_3_collision" class="collision" size="0.035"
                        fromto="0 0.03 0 0 0.0996 0"/>
                  <geom name="tool_visual" class="visual" size="0.02" fromto="0 0.0996 0 0 0.18 0"
                        material="arm6_dark"/>
                  <geom name="tool_collision" class="collision" size="0.02"
                        fromto="0 0.0996 0 0 0.18 0"/>
                  <site name="tool_tip" pos="0 0.18 0"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <exclude name="exclude_base_shoulder" body1="base" body2="shoulder_link"/>
    <exclude name="exclude_base_upper_arm" body1="base" body2="upper_arm_link"/>
    <exclude name="exclude_forearm_wrist_2" body1="forearm_link" body2="wrist_2_link"/>
    <exclude name="exclude_wrist_1_wrist_3" body1="wrist_1_link" body2="wrist_3_link"/>
  </contact>

  <keyframe>
    <key name="home" qpos="0 -1.5708 1.5708 -1.5708 -1.5708 0"/>
  </keyframe>
</mujoco>
