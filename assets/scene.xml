<!-- ODIN with light and a sea floor 5 m below the origin, for MuJoCo's interactive viewer. -->
<mujoco model="odin scene">
  <include file="odin.xml"/>
  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3"/>
    <rgba haze="0.1 0.25 0.35 1"/>
  </visual>
  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.1 0.3 0.45" rgb2="0 0.05 0.1" width="512" height="512"/>
    <texture name="sand" type="2d" builtin="checker" rgb1="0.55 0.5 0.4" rgb2="0.5 0.45 0.35" width="300" height="300"/>
    <material name="sand" texture="sand" texrepeat="10 10" reflectance="0"/>
  </asset>
  <worldbody>
    <light pos="0 0 5" dir="0 0 -1" directional="true"/>
    <geom name="sea_floor" type="plane" size="0 0 0.05" pos="0 0 -5" material="sand" contype="0" conaffinity="0"/>
  </worldbody>
</mujoco>
