<!--
  The USM in open water: the medium (density, viscosity), gravity, integrator, light, a visual
  sea floor and cameras. The robot itself is usm.xml.
-->
<mujoco model="usm scene">
  <include file="usm.xml"/>

  <!-- Euler: joint damping is integrated implicitly, the ellipsoid fluid model stays cheap -->
  <option timestep="0.002" integrator="Euler" density="1000" viscosity="0.0009" gravity="0 0 -9.81"/>

  <statistic center="1.65 0 0" extent="3.5"/>

  <visual>
    <headlight diffuse="0.5 0.5 0.5" ambient="0.3 0.3 0.35" specular="0 0 0"/>
    <rgba haze="0.1 0.3 0.45 1"/>
    <global azimuth="-90" elevation="-20" offwidth="1280" offheight="720"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.15 0.45 0.6" rgb2="0.0 0.05 0.1" width="512" height="3072"/>
    <texture name="seabed" type="2d" builtin="checker" mark="edge" rgb1="0.55 0.5 0.38" rgb2="0.48 0.44 0.33"
             markrgb="0.4 0.37 0.28" width="300" height="300"/>
    <material name="seabed" texture="seabed" texrepeat="10 10" texuniform="true" reflectance="0"/>
  </asset>

  <worldbody>
    <!-- no shadow map: a 640x480 frame renders in about 30 ms on CPU instead of 60-70 ms -->
    <light name="sun" pos="1.65 0 6" dir="0 0 -1" directional="true" diffuse="0.6 0.65 0.7"
           castshadow="false"/>
    <geom name="seabed" type="plane" pos="0 0 -2.5" size="0 0 0.05" material="seabed"
          contype="0" conaffinity="0"/>
    <camera name="overview" pos="1.2 -3.0 1.5" mode="targetbodycom" target="link0"/>
    <camera name="top" pos="1.65 0 6" xyaxes="1 0 0 0 1 0"/>
    <!-- fixed side view: shows how the base moves while the end-effector works -->
    <camera name="side" pos="1.3 -3.4 0.25" xyaxes="1 0 0 0 0.07 1"/>
  </worldbody>
</mujoco>
