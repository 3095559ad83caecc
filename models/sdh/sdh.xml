<!--
  Schunk SDH2 three-finger hand, built from primitives for quatgrasp.

  Figures (sources and build notes in README.md beside this file): public ROS description
  schunk_description/urdf/sdh/sdh.urdf.xacro, Schunk's SDH datasheet and SDHLibrary, RobWork's SchunkHand.
  - Frame: origin at the mounting flange, z out of the palm.
  - Finger bases 0.0745 m above the flange on a 0.0381 m circle, 120 degrees apart: thumb at (-0.03811, 0),
    fingers 2 and 3 at (0.01905, +-0.033). Proximal joint 0.0165 m above the base, distal joint 0.0865 m
    further, distal link 0.0685 m to the tip. Finger joints turn about the finger's local y axis, so a
    positive angle tilts the finger towards its local +x, which points at the opposing finger(s).
  - Masses: palm 1.029 kg; per finger knuckle 0.047, proximal 0.167, distal 0.093 kg (1.95 kg in all).
  - The mirrored knuckle of fingers 2 and 3 is two hinges tied by a joint equality (eight hinges, seven
    actuators). Torque limits: proximal and knuckle 2.1 N m, distal 1.4 N m; joint damping sets the top
    speed near the datasheet's 100 deg/s at the torque limit.
  - Pads 20 mm wide: distal pads rubber (friction 1.0), proximal links plastic (0.4).
  Collision geoms are group 3, visual geoms group 2. Contacts (measured on two-finger pinches, see README.md): condim 6 with
  torsional/rolling friction on the pads, solref 0.004, solimp (0.95, 0.99, 0.5 mm), elliptic cones, impratio 10.
-->
<mujoco model="schunk_sdh2">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10"/>

  <default>
    <default class="sdh">
      <joint type="hinge" axis="0 1 0" range="-1.571 1.571" damping="1.2" armature="0.005"/>
      <position kp="20" forcerange="-2.1 2.1" ctrlrange="-1.571 1.571"/>
      <default class="distal_joint">
        <joint damping="0.8"/>
        <position kp="14" forcerange="-1.4 1.4"/>
      </default>
      <default class="knuckle_joint">
        <!-- the knuckle drive moves both mirrored hinges: each carries half of the drive's damping -->
        <joint axis="0 0 1" range="0 1.571" damping="0.6"/>
        <position ctrlrange="0 1.571"/>
      </default>
      <default class="visual">
        <geom type="box" contype="0" conaffinity="0" group="2" density="0" rgba="0.55 0.57 0.6 1"/>
        <default class="visual_pad">
          <geom rgba="0.12 0.12 0.12 1"/>
        </default>
      </default>
      <default class="collision">
        <geom type="box" group="3" condim="6" priority="1" friction="0.4 0.005 0.0005"
              solref="0.004 1" solimp="0.95 0.99 0.0005" rgba="0.8 0.3 0.2 0.5"/>
        <!-- rubber pads: torsional 1 cm and rolling 5 mm friction stand in for the pressed 20 mm pad's area
             (a point contact cannot resist the pivot about the axis through a two-finger pinch) -->
        <default class="pad_rubber">
          <geom friction="1.0 0.01 0.005"/>
        </default>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- TCP sites: the centroid of the closing fingers' distal pad centres at the preset's nominal (RobWork)
         close, where the closing fingers meet -->
    <body name="sdh_palm" childclass="sdh">
      <geom class="collision" name="palm" type="cylinder" size="0.045 0.03725" pos="0 0 0.03725" mass="1.029"/>
      <geom class="visual" name="palm_visual" type="cylinder" size="0.045 0.03725" pos="0 0 0.03725"/>
      <site name="tcp_par" pos="0.01905 0 0.2085" size="0.004" rgba="1 0 0 1" group="4"/>
      <site name="tcp_cyl" pos="-0.00678 0 0.21" size="0.004" rgba="1 0 0 1" group="4"/>
      <site name="tcp_ball" pos="0 0 0.21" size="0.004" rgba="1 0 0 1" group="4"/>

      <!-- thumb: fixed knuckle, its local +x points at fingers 2 and 3 -->
      <body name="thumb_knuckle" pos="-0.03811 0 0.0745">
        <geom class="collision" name="thumb_knuckle" type="cylinder" size="0.013 0.00825" pos="0 0 0.00825" mass="0.047"/>
        <geom class="visual" type="cylinder" size="0.013 0.00825" pos="0 0 0.00825"/>
        <body name="thumb_proximal" pos="0 0 0.0165">
          <joint name="thumb_proximal"/>
          <geom class="collision" name="thumb_proximal" size="0.01 0.01 0.04325" pos="0 0 0.04325" mass="0.167"/>
          <geom class="visual" size="0.01 0.01 0.04325" pos="0 0 0.04325"/>
          <geom class="visual" type="cylinder" size="0.011 0.0105" quat="0.7071068 0.7071068 0 0"/>
          <body name="thumb_distal" pos="0 0 0.0865">
            <joint name="thumb_distal" class="distal_joint"/>
            <geom class="collision" name="thumb_distal" size="0.008 0.01 0.03425" pos="-0.002 0 0.03425" mass="0.093"/>
            <geom class="pad_rubber" name="thumb_pad" size="0.002 0.01 0.031" pos="0.008 0 0.0375" mass="0"/>
            <geom class="visual" size="0.008 0.01 0.03425" pos="-0.002 0 0.03425"/>
            <geom class="visual_pad" size="0.002 0.01 0.031" pos="0.008 0 0.0375"/>
            <geom class="visual" type="cylinder" size="0.0105 0.0105" quat="0.7071068 0.7071068 0 0"/>
          </body>
        </body>
      </body>

      <!-- finger 2: base turned 180 deg about z (local +x towards the thumb), knuckle about +z -->
      <body name="finger2_knuckle" pos="0.01905 0.033 0.0745" quat="0 0 0 1">
        <joint name="knuckle" class="knuckle_joint"/>
        <geom class="collision" name="finger2_knuckle" type="cylinder" size="0.013 0.00825" pos="0 0 0.00825" mass="0.047"/>
        <geom class="visual" type="cylinder" size="0.013 0.00825" pos="0 0 0.00825"/>
        <body name="finger2_proximal" pos="0 0 0.0165">
          <joint name="finger2_proximal"/>
          <geom class="collision" name="finger2_proximal" size="0.01 0.01 0.04325" pos="0 0 0.04325" mass="0.167"/>
          <geom class="visual" size="0.01 0.01 0.04325" pos="0 0 0.04325"/>
          <geom class="visual" type="cylinder" size="0.011 0.0105" quat="0.7071068 0.7071068 0 0"/>
          <body name="finger2_distal" pos="0 0 0.0865">
            <joint name="finger2_distal" class="distal_joint"/>
            <geom class="collision" name="finger2_distal" size="0.008 0.01 0.03425" pos="-0.002 0 0.03425" mass="0.093"/>
            <geom class="pad_rubber" name="finger2_pad" size="0.002 0.01 0.031" pos="0.008 0 0.0375" mass="0"/>
            <geom class="visual" size="0.008 0.01 0.03425" pos="-0.002 0 0.03425"/>
            <geom class="visual_pad" size="0.002 0.01 0.031" pos="0.008 0 0.0375"/>
            <geom class="visual" type="cylinder" size="0.0105 0.0105" quat="0.7071068 0.7071068 0 0"/>
          </body>
        </body>
      </body>

      <!-- finger 3: mirror of finger 2, knuckle about -z so the same angle turns it the other way -->
      <body name="finger3_knuckle" pos="0.01905 -0.033 0.0745" quat="0 0 0 1">
        <joint name="knuckle_mirror" class="knuckle_joint" axis="0 0 -1"/>
        <geom class="collision" name="finger3_knuckle" type="cylinder" size="0.013 0.00825" pos="0 0 0.00825" mass="0.047"/>
        <geom class="visual" type="cylinder" size="0.013 0.00825" pos="0 0 0.00825"/>
        <body name="finger3_proximal" pos="0 0 0.0165">
          <joint name="finger3_proximal"/>
          <geom class="collision" name="finger3_proximal" size="0.01 0.01 0.04325" pos="0 0 0.04325" mass="0.167"/>
          <geom class="visual" size="0.01 0.01 0.04325" pos="0 0 0.04325"/>
          <geom class="visual" type="cylinder" size="0.011 0.0105" quat="0.7071068 0.7071068 0 0"/>
          <body name="finger3_distal" pos="0 0 0.0865">
            <joint name="finger3_distal" class="distal_joint"/>
            <geom class="collision" name="finger3_distal" size="0.008 0.01 0.03425" pos="-0.002 0 0.03425" mass="0.093"/>
            <geom class="pad_rubber" name="finger3_pad" size="0.002 0.01 0.031" pos="0.008 0 0.0375" mass="0"/>
            <geom class="visual" size="0.008 0.01 0.03425" pos="-0.002 0 0.03425"/>
            <geom class="visual_pad" size="0.002 0.01 0.031" pos="0.008 0 0.0375"/>
            <geom class="visual" type="cylinder" size="0.0105 0.0105" quat="0.7071068 0.7071068 0 0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <equality>
    <!-- the mirrored knuckle drive: finger 3's knuckle follows finger 2's (ROS: mimic joint) -->
    <joint name="knuckle_mirror" joint1="knuckle_mirror" joint2="knuckle" polycoef="0 1 0 0 0"
           solref="0.004 1"/>
  </equality>

  <actuator>
    <position name="thumb_proximal" joint="thumb_proximal" class="sdh"/>
    <position name="thumb_distal" joint="thumb_distal" class="distal_joint"/>
    <position name="knuckle" joint="knuckle" class="knuckle_joint"/>
    <position name="finger2_proximal" joint="finger2_proximal" class="sdh"/>
    <position name="finger2_distal" joint="finger2_distal" class="distal_joint"/>
    <position name="finger3_proximal" joint="finger3_proximal" class="sdh"/>
    <position name="finger3_distal" joint="finger3_distal" class="distal_joint"/>
  </actuator>
</mujoco>
