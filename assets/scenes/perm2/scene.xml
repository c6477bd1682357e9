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
  </asset>

  <worldbody>
    <geom name="floor" size="5.1 5.1 0.05" pos="0 0 -0.05" type="box" material="floor"/>
    <geom name="ceiling" size="5.1 5.1 0.05" pos="0 0 4.05" type="box" rgba="0.8 0.85 0.9 0.05"/>
    <geom name="boundary_0" size="0.05 5 2" pos="5.05 0 2" type="box" rgba="0.8 0.85 0.9 0.12"/>
    <geom name="boundary_1" size="0.05 5 2" pos="-5.05 0 2" type="box" rgba="0.8 0.85 0.9 0.12"/>
    <geom name="boundary_2" size="5 0.05 2" pos="0 5.05 2" type="box" rgba="0.8 0.85 0.9 0.12"/>
    <geom name="boundary_3" size="5 0.05 2" pos="0 -5.05 2" type="box" rgba="0.8 0.85 0.9 0.12"/>
    <geom name="wall_0" size="0.1 1.76773 1.93808" pos="3.94812 -1.65588 1.93808" type="box" rgba="0.55 0.6 0.7 1"/>
    <geom name="wall_1" size="0.1 2.08794 1.56733" pos="-1.39221 0.38429 1.56733" type="box" rgba="0.55 0.6 0.7 1"/>
    <geom name="wall_2" size="0.1 1.71561 0.909526" pos="0.546054 -0.987632 0.909526" type="box" rgba="0.55 0.6 0.7 1"/>
    <geom name="wall_3" size="0.1 1.52408 1.69403" pos="2.68795 -2.04871 1.69403" type="box" rgba="0.55 0.6 0.7 1"/>
    <geom name="pillar_0" size="0.231198 2" pos="-1.87888 3.93497 2" type="cylinder" rgba="0.45 0.5 0.45 1"/>
    <geom name="pillar_1" size="0.326528 2" pos="2.44479 3.78055 2" type="cylinder" rgba="0.45 0.5 0.45 1"/>
    <geom name="pillar_2" size="0.328944 2" pos="-2.96867 -1.34108 2" type="cylinder" rgba="0.45 0.5 0.45 1"/>
    <geom name="pillar_3" size="0.205757 2" pos="-4.08914 -4.08387 2" type="cylinder" rgba="0.45 0.5 0.45 1"/>
    <geom name="pillar_4" size="0.188096 2" pos="4.04405 2.67195 2" type="cylinder" rgba="0.45 0.5 0.45 1"/>
    <geom name="pillar_5" size="0.286674 2" pos="2.23579 1.24626 2" type="cylinder" rgba="0.45 0.5 0.45 1"/>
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
    <body name="goal" pos="-0.25 2.75 2.25" mocap="true">
      <geom name="goal_marker" class="visual" size="0.15" rgba="0.9 0.1 0.1 0.8"/>
    </body>
  </worldbody>

  <actuator>
    <general name="uav_vx" joint="uav_x" ctrlrange="-4 4" ctrllimited="true" forcelimited="true" forcerange="-30 30" input="vel" biastype="affine" gainprm="40" biasprm="0 0 -40"/>
    <general name="uav_vy" joint="uav_y" ctrlrange="-4 4" ctrllimited="true" forcelimited="true" forcerange="-30 30" input="vel" biastype="affine" gainprm="40" biasprm="0 0 -40"/>
    <general name="uav_vz" joint="uav_z" ctrlrange="-4 4" ctrllimited="true" forcelimited="true" forcerange="-30 30" input="vel" biastype="affine" gainprm="40" biasprm="0 0 -40"/>
  </actuator>

  <keyframe>
    <key name="start" qpos="-3.25 0.25 2.75"/>
  </keyframe>
</mujoco>
