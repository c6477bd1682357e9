<mujoco model="uav_nav_static">
  <compiler angle="radian" meshdir="meshes"/>

  <option timestep="0.02" integrator="implicitfast"/>


  <visual>
    <global offwidth="1280" offheight="960"/>
    <headlight ambient="0.35 0.35 0.35"/>
  </visual>

  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="2" density="0"/>
    </default>
    <default class="collision">
      <geom group="3" rgba="0.5 0.5 0.5 0.3"/>
    </default>
  </default>

  <asset>
    <texture type="2d" colorspace="auto" name="grid" builtin="checker" rgb1="0.25 0.28 0.32" rgb2="0.32 0.35 0.4" width="256" height="256"/>
    <material name="floor" texture="grid" texrepeat="10 10"/>
    <mesh name="uav_frame" content_type="model/stl" file="uav_frame.stl"/>
    <mesh name="mover_frame" content_type="model/stl" file="mover_frame.stl"/>
  </asset>

  <worldbody>
    <geom name="floor" size="5.1 5.1 0.05" pos="0 0 -0.05" type="box" material="floor"/>
    <geom name="ceiling" size="5.1 5.1 0.05" pos="0 0 4.05" type="box" rgba="0.8 0.85 0.9 0.05"/>
    <geom name="boundary_0" size="0.05 5 2" pos="5.05 0 2" type="box" rgba="0.8 0.85 0.9 0.12"/>
    <geom name="boundary_1" size="0.05 5 2" pos="-5.05 0 2" type="box" rgba="0.8 0.85 0.9 0.12"/>
    <geom name="boundary_2" size="5 0.05 2" pos="0 5.05 2" type="box" rgba="0.8 0.85 0.9 0.12"/>
    <geom name="boundary_3" size="5 0.05 2" pos="0 -5.05 2" type="box" rgba="0.8 0.85 0.9 0.12"/>
    <geom name="wall_0" size="0.1 1.12847 1.04601" pos="-0.588483 -0.184349 1.04601" type="box" rgba="0.55 0.6 0.7 1"/>
    <geom name="wall_1" size="1.18811 0.1 1.35093" pos="0.318955 2.41212 1.35093" type="box" rgba="0.55 0.6 0.7 1"/>
    <geom name="wall_2" size="0.1 1.48587 1.58679" pos="2.51601 -0.174019 1.58679" type="box" rgba="0.55 0.6 0.7 1"/>
    <geom name="wall_3" size="1.98659 0.1 1.7219" pos="-0.638741 3.88981 1.7219" type="box" rgba="0.55 0.6 0.7 1"/>
    <geom name="pillar_0" size="0.164959 2" pos="-1.81107 -1.13408 2" type="cylinder" rgba="0.45 0.5 0.45 1"/>
    <geom name="pillar_1" size="0.255039 2" pos="-2.97055 -3.4467 2" type="cylinder" rgba="0.45 0.5 0.45 1"/>
    <geom name="pillar_2" size="0.205907 2" pos="-0.738306 -3.84355 2" type="cylinder" rgba="0.45 0.5 0.45 1"/>
    <geom name="pillar_3" size="0.345913 2" pos="3.87839 1.31257 2" type="cylinder" rgba="0.45 0.5 0.45 1"/>
    <geom name="pillar_4" size="0.274598 2" pos="-3.76938 -1.76625 2" type="cylinder" rgba="0.45 0.5 0.45 1"/>
    <geom name="pillar_5" size="0.239461 2" pos="-3.88281 2.32204 2" type="cylinder" rgba="0.45 0.5 0.45 1"/>
    <camera name="overview" quat="0.92388 0.382683 0 0" pos="0 -11.5 11" fovy="55"/>
    <light name="sun" castshadow="false" pos="0 0 7" dir="0.188144 0.282216 -0.940721" diffuse="0.6 0.6 0.6" type="directional"/>
    <body name="uav" gravcomp="1">
      <joint name="uav_x" type="slide" axis="1 0 0"/>
      <joint name="uav_y" type="slide" axis="0 1 0"/>
      <joint name="uav_z" type="slide"/>
      <geom name="uav_visual" class="visual" quat="1 0 0 0" type="mesh" rgba="0.15 0.35 0.9 1" mesh="uav_frame"/>
      <geom name="uav_collision" class="collision" size="0.15" mass="1"/>
      <site name="uav_centre" size="0.02"/>
      <camera name="uav_fpv" quat="-0.5 -0.5 0.5 0.5" pos="0.1 0 0" fovy="90"/>
      <camera name="uav_chase" quat="0.601501 0.371748 -0.371748 -0.601501" pos="-2 0 1" mode="track" fovy="60"/>
    </body>
    <body name="mover_0" pos="1.3511 -1.59558 1.4645" mocap="true">
      <geom name="mover_0_visual" class="visual" quat="1 0 0 0" type="mesh" rgba="0.9 0.45 0.1 1" mesh="mover_frame"/>
      <geom name="mover_0" class="collision" size="0.25"/>
    </body>
    <body name="mover_1" pos="-0.5 -2.25 1.13839" mocap="true">
      <geom name="mover_1_visual" class="visual" quat="1 0 0 0" type="mesh" rgba="0.9 0.45 0.1 1" mesh="mover_frame"/>
      <geom name="mover_1" class="collision" size="0.25"/>
    </body>
    <body name="mover_2" pos="-3.93514 -0.0621658 2.40164" mocap="true">
      <geom name="mover_2_visual" class="visual" quat="1 0 0 0" type="mesh" rgba="0.9 0.45 0.1 1" mesh="mover_frame"/>
      <geom name="mover_2" class="collision" size="0.25"/>
    </body>
    <body name="mover_3" pos="1.724 1.32064 1.64908" mocap="true">
      <geom name="mover_3_visual" class="visual" quat="1 0 0 0" type="mesh" rgba="0.9 0.45 0.1 1" mesh="mover_frame"/>
      <geom name="mover_3" class="collision" size="0.25"/>
    </body>
    <body name="mover_4" pos="1.75 0 1.76885" mocap="true">
      <geom name="mover_4_visual" class="visual" quat="1 0 0 0" type="mesh" rgba="0.9 0.45 0.1 1" mesh="mover_frame"/>
      <geom name="mover_4" class="collision" size="0.25"/>
    </body>
    <body name="mover_5" pos="3.68242 4.57995 2.86278" mocap="true">
      <geom name="mover_5_visual" class="visual" quat="1 0 0 0" type="mesh" rgba="0.9 0.45 0.1 1" mesh="mover_frame"/>
      <geom name="mover_5" class="collision" size="0.25"/>
    </body>
    <body name="mover_6" pos="-4.55361 1.64014 1.01571" mocap="true">
      <geom name="mover_6_visual" class="visual" quat="1 0 0 0" type="mesh" rgba="0.9 0.45 0.1 1" mesh="mover_frame"/>
      <geom name="mover_6" class="collision" size="0.25"/>
    </body>
    <body name="mover_7" pos="1.75 -0.5 2.015" mocap="true">
      <geom name="mover_7_visual" class="visual" quat="1 0 0 0" type="mesh" rgba="0.9 0.45 0.1 1" mesh="mover_frame"/>
      <geom name="mover_7" class="collision" size="0.25"/>
    </body>
    <body name="mover_8" pos="3.28597 -2.85216 3.14814" mocap="true">
      <geom name="mover_8_visual" class="visual" quat="1 0 0 0" type="mesh" rgba="0.9 0.45 0.1 1" mesh="mover_frame"/>
      <geom name="mover_8" class="collision" size="0.25"/>
    </body>
    <body name="mover_9" pos="1.08515 -4.4356 1.81036" mocap="true">
      <geom name="mover_9_visual" class="visual" quat="1 0 0 0" type="mesh" rgba="0.9 0.45 0.1 1" mesh="mover_frame"/>
      <geom name="mover_9" class="collision" size="0.25"/>
    </body>
    <body name="goal" pos="-3.75 3.75 2.75" mocap="true">
      <geom name="goal_marker" class="visual" size="0.15" rgba="0.9 0.1 0.1 0.8"/>
    </body>
  </worldbody>

  <actuator>
    <general name="uav_vx" joint="uav_x" ctrlrange="-4 4" ctrllimited="true" forcelimited="true" forcerange="-30 30" input="vel" biastype="affine" gainprm="40" biasprm="0 0 -40"/>
    <general name="uav_vy" joint="uav_y" ctrlrange="-4 4" ctrllimited="true" forcelimited="true" forcerange="-30 30" input="vel" biastype="affine" gainprm="40" biasprm="0 0 -40"/>
    <general name="uav_vz" joint="uav_z" ctrlrange="-4 4" ctrllimited="true" forcelimited="true" forcerange="-30 30" input="vel" biastype="affine" gainprm="40" biasprm="0 0 -40"/>
  </actuator>

  <keyframe>
    <key name="start" qpos="-2.25 0.25 1.25"/>
  </keyframe>
</mujoco>
