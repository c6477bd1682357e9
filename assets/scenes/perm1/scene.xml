<mujoco model="uav_nav_empty">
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
    <body name="goal" pos="0.25 3.25 0.75" mocap="true">
      <geom name="goal_marker" class="visual" size="0.15" rgba="0.9 0.1 0.1 0.8"/>
    </body>
  </worldbody>

  <actuator>
    <general name="uav_vx" joint="uav_x" ctrlrange="-4 4" ctrllimited="true" forcelimited="true" forcerange="-30 30" input="vel" biastype="affine" gainprm="40" biasprm="0 0 -40"/>
    <general name="uav_vy" joint="uav_y" ctrlrange="-4 4" ctrllimited="true" forcelimited="true" forcerange="-30 30" input="vel" biastype="affine" gainprm="40" biasprm="0 0 -40"/>
    <general name="uav_vz" joint="uav_z" ctrlrange="-4 4" ctrllimited="true" forcelimited="true" forcerange="-30 30" input="vel" biastype="affine" gainprm="40" biasprm="0 0 -40"/>
  </actuator>

  <keyframe>
    <key name="start" qpos="1.25 -0.25 1.75"/>
  </keyframe>
</mujoco>
