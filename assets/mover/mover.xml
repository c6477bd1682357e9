<mujoco model="mover">
  <compiler angle="radian" meshdir="meshes"/>

  <option timestep="0.02" integrator="implicitfast"/>

  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="2" density="0"/>
    </default>
    <default class="collision">
      <geom group="3" rgba="0.5 0.5 0.5 0.3"/>
    </default>
  </default>

  <asset>
    <mesh name="mover_frame" content_type="model/stl" file="mover_frame.stl"/>
  </asset>

  <worldbody>
    <body name="mover_0" pos="0 0 1" mocap="true">
      <geom name="mover_0_visual" class="visual" quat="1 0 0 0" type="mesh" rgba="0.9 0.45 0.1 1" mesh="mover_frame"/>
      <geom name="mover_0" class="collision" size="0.25"/>
    </body>
  </worldbody>
</mujoco>
