<!--
  A simple one-DOF parallel-jaw gripper for quatgrasp: a 0.3 kg base, two 50 g jaws on slides tied by a
  joint equality, one position actuator limited to 40 N. The jaws' inner rubber pads start 90 mm apart
  and meet at 45 mm travel; the close target (50 mm) lies beyond contact. Frame: flange at the origin,
  z out of the palm, the jaws close along y. Collision geoms group 3, visual geoms group 2.
-->
<mujoco model="parallel_jaw">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10"/>

  <default>
    <default class="jaw">
      <joint type="slide" range="0 0.05" damping="20" armature="0.01"/>
      <position kp="800" forcerange="-40 40" ctrlrange="0 0.05"/>
      <default class="visual">
        <geom type="box" contype="0" conaffinity="0" group="2" density="0" rgba="0.5 0.55 0.6 1"/>
      </default>
      <default class="collision">
        <geom type="box" group="3" condim="6" priority="1" friction="1.0 0.005 0.0001"
              solref="0.004 1" solimp="0.95 0.99 0.0005"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="jaw_base" childclass="jaw">
      <geom class="collision" name="base" size="0.02 0.065 0.015" pos="0 0 0.015" mass="0.3"/>
      <geom class="visual" size="0.02 0.065 0.015" pos="0 0 0.015"/>
      <site name="tcp" pos="0 0 0.07" size="0.004" rgba="1 0 0 1" group="4"/>
      <body name="jaw_left" pos="0 0.05 0.06">
        <joint name="jaw" axis="0 -1 0"/>
        <geom class="collision" name="jaw_left" size="0.01 0.005 0.03" mass="0.05"/>
        <geom class="visual" size="0.01 0.005 0.03"/>
      </body>
      <body name="jaw_right" pos="0 -0.05 0.06">
        <joint name="jaw_mirror" axis="0 1 0"/>
        <geom class="collision" name="jaw_right" size="0.01 0.005 0.03" mass="0.05"/>
        <geom class="visual" size="0.01 0.005 0.03"/>
      </body>
    </body>
  </worldbody>

  <equality>
    <joint name="jaw_mirror" joint1="jaw_mirror" joint2="jaw" polycoef="0 1 0 0 0" solref="0.004 1"/>
  </equality>

  <actuator>
    <position name="jaw" joint="jaw" class="jaw"/>
  </actuator>
</mujoco>
