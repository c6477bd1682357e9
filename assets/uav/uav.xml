<mujoco model="uav">
  <compiler angle="radian" meshdir="meshes"/>

  <option timestep="0.02" integrator="implicitfast"/>

  <size nkey="1"/>

  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="2" density="0"/>
    </default>
    <default class="collision">
      <geom group="3" rgba="0.5 0.5 0.5 0.3"/>
    </default>
  </default>

  <asset>
    <mesh name="uav_frame" content_type="model/stl" file="uav_frame.stl"/>
  </asset>

  <worldbody>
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
  </worldbody>

  <actuator>
    <general name="uav_vx" joint="uav_x" ctrlrange="-4 4" ctrllimited="true" forcelimited="true" forcerange="-30 30" input="vel" biastype="affine" gainprm="40" biasprm="0 0 -40"/>
    <general name="uav_vy" joint="uav_y" ctrlrange="-4 4" ctrllimited="true" forcelimited="true" forcerange="-30 30" input="vel" biastype="affine" gainprm="40" biasprm="0 0 -40"/>
    <general name="uav_vz" joint="uav_z" ctrlrange="-4 4" ctrllimited="true" forcelimited="true" forcerange="-30 30" input="vel" biastype="affine" gainprm="40" biasprm="0 0 -40"/>
  </actuator>

  <keyframe>
    <key name="hover" qpos="0 0 1"/>
  </keyframe>
</mujoco>
