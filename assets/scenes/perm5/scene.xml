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
    <geom name="wall_0" size="2.41458 0.1 1.38916" pos="-1.08692 2.65673 1.38916" type="box" rgba="0.55 0.6 0.7 1"/>
    <geom name="wall_1" size="1.8833 0.1 0.866853" pos="0.0936215 -1.05874 0.866853" type="box" rgba="0.55 0.6 0.7 1"/>
    <geom name="wall_2" size="2.33469 0.1 1.42302" pos="2.0599 3.96859 1.42302" type="box" rgba="0.55 0.6 0.7 1"/>
    <geom name="wall_3" size="2.05155 0.1 1.94119" pos="-2.2759 -3.76587 1.94119" type="box" rgba="0.55 0.6 0.7 1"/>
    <geom name="pillar_0" size="0.32141 2" pos="-1.95224 0.728962 2" type="cylinder" rgba="0.45 0.5 0.45 1"/>
    <geom name="pillar_1" size="0.294177 2" pos="4.0226 -3.04894 2" type="cylinder" rgba="0.45 0.5 0.45 1"/>
    <geom name="pillar_2" size="0.341703 2" pos="0.32892 1.19954 2" type="cylinder" rgba="0.45 0.5 0.45 1"/>
    <geom name="pillar_3" size="0.209929 2" pos="3.04564 1.71786 2" type="cylinder" rgba="0.45 0.5 0.45 1"/>
    <geom name="pillar_4" size="0.345696 2" pos="3.75972 -1.49622 2" type="cylinder" rgba="0.45 0.5 0.45 1"/>
    <geom name="pillar_5" size="0.170384 2" pos="-3.86548 -2.07863 2" type="cylinder" rgba="0.45 0.5 0.45 1"/>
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
    <body name="mover_0" pos="-2.34843 -2.98126 1.97849" mocap="true">
      <geom name="mover_0_visual" class="visual" quat="1 0 0 0" type="mesh" rgba="0.9 0.45 0.1 1" mesh="mover_frame"/>
      <geom name="mover_0" class="collision" size="0.25"/>
    </body>
    <body name="mover_1" pos="-1.75 4 1.93216" mocap="true">
      <geom name="mover_1_visual" class="visual" quat="1 0 0 0" type="mesh" rgba="0.9 0.45 0.1 1" mesh="mover_frame"/>
      <geom name="mover_1" class="collision" size="0.25"/>
    </body>
    <body name="mover_2" pos="4.56163 1.8477 3.09546" mocap="true">
      <geom name="mover_2_visual" class="visual" quat="1 0 0 0" type="mesh" rgba="0.9 0.45 0.1 1" mesh="mover_frame"/>
      <geom name="mover_2" class="collision" size="0.25"/>
    </body>
    <body name="mover_3" pos="-0.833924 3.9997 3.33687" mocap="true">
      <geom name="mover_3_visual" class="visual" quat="1 0 0 0" type="mesh" rgba="0.9 0.45 0.1 1" mesh="mover_frame"/>
      <geom name="mover_3" class="collision" size="0.25"/>
    </body>
    <body name="goal" pos="-4.25 0.75 1.25" mocap="true">
      <geom name="goal_marker" class="visual" size="0.15" rgba="0.9 0.1 0.1 0.8"/>
    </body>
  </worldbody>

  <actuator>
    <general name="uav_vx" joint="uav_x" ctrlrange="-4 4" ctrllimited="true" forcelimited="true" forcerange="-30 30" input="vel" biastype="affine" gainprm="40" biasprm="0 0 -40"/>
    <general name="uav_vy" joint="uav_y" ctrlrange="-4 4" ctrllimited="true" forcelimited="true" forcerange="-30 30" input="vel" biastype="affine" gainprm="40" biasprm="0 0 -40"/>
    <general name="uav_vz" joint="uav_z" ctrlrange="-4 4" ctrllimited="true" forcelimited="true" forcerange="-30 30" input="vel" biastype="affine" gainprm="40" biasprm="0 0 -40"/>
  </actuator>

  <keyframe>
    <key name="start" qpos="2.75 -0.25 0.75"/>
  </keyframe>
</mujoco>
