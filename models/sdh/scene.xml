<!--
  The Schunk SDH2 model on its own: the hand standing on its mounting flange on a floor, under a light.
  Open it with   python -m mujoco.viewer --mjcf models/sdh/scene.xml
  The hand is fixed to the world here (quatgrasp's simulator gives its root body a free joint instead);
  the actuators hold the fingers where the viewer's control sliders put them (radians).
-->
<mujoco model="schunk_sdh2 scene">
  <include file="sdh.xml"/>

  <statistic center="0 0 0.12" extent="0.4"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="140" elevation="-25"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512" height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
             markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5" reflectance="0.2"/>
  </asset>

  <worldbody>
    <light pos="0 0 1.5" dir="0 0 -1" directional="true"/>
    <geom name="floor" size="0 0 0.05" type="plane" material="groundplane"/>
  </worldbody>

  <contact>
    <!-- MuJoCo drops parent-child contacts except where the parent is welded to the world. Fixed here, the
         thumb's jointless knuckle is welded to the world, so without this its proximal link would collide
         with it and the thumb could not open. (On a free or arm-mounted hand the usual filter applies.) -->
    <exclude body1="thumb_knuckle" body2="thumb_proximal"/>
  </contact>
</mujoco>
