<!--
  Table-top scene shared by every task. `$franka` is replaced at run time with the
  `franka_assets` folder of the installed gymnasium-robotics package (see scene.py);
  `$objects` with the task's bodies. The robot base sits on the table top (z = 0),
  +x points away from the robot, into the workspace.
-->
<mujoco model="lerobot_env_panda">
  <include file="$franka/assets.xml"/>
  <compiler angle="radian" meshdir="$franka/meshes" autolimits="true"/>
  <option timestep="0.002" cone="elliptic" impratio="10" integrator="implicitfast"/>
  <visual>
    <global offwidth="640" offheight="480"/>
    <quality shadowsize="0"/>
    <headlight ambient="0.25 0.25 0.25" diffuse="0.3 0.3 0.3" specular="0 0 0"/>
  </visual>

  <asset>
    <texture name="wood" type="2d" builtin="flat" rgb1="0.62 0.45 0.28" width="8" height="8"/>
    <material name="table" rgba="0.52 0.50 0.47 1"/>
    <material name="floor" rgba="0.30 0.32 0.35 1"/>
    <material name="wood" rgba="0.62 0.43 0.25 1"/>
    <material name="wood_dark" rgba="0.48 0.32 0.18 1"/>
  </asset>

  <default>
    <default class="object">
      <geom contype="1" conaffinity="1" condim="3" friction="1 0.005 0.0001"/>
    </default>
  </default>

  <worldbody>
    <light name="key" pos="0.6 -0.6 1.6" dir="-0.3 0.5 -1" diffuse="0.5 0.5 0.5" castshadow="false"/>
    <light name="fill" pos="0.2 0.8 1.4" dir="0.2 -0.6 -1" diffuse="0.3 0.3 0.3" castshadow="false"/>
    <geom name="floor" type="plane" size="3 3 0.1" pos="0 0 -0.76" material="floor" contype="0" conaffinity="0"/>
    <geom name="table" type="box" size="0.55 0.6 0.38" pos="0.35 0 -0.38" material="table"
          contype="1" conaffinity="1" friction="1 0.005 0.0001"/>
    <body name="workspace" pos="0.5 0 0.05"/>
    <!-- top: straight down over the workspace, image "up" is +x (away from the robot). -->
    <camera name="top" pos="0.5 0 0.9" xyaxes="0 -1 0 1 0 0" fovy="50"/>
    <!-- front: facing the robot from the far side of the table. -->
    <camera name="front" pos="1.25 0 0.6" mode="targetbody" target="workspace" fovy="45"/>
    <body name="robot_base" pos="0 0 0">
      <include file="$franka/chain.xml"/>
    </body>
    $objects
  </worldbody>

  <include file="$franka/actuator.xml"/>
</mujoco>
