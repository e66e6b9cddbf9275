<!-- Table: the humanoid at an empty table, for skills of your own and for tests of control that need free space. -->
<mujoco model="humanoid table">
  <include file="robot.xml"/>

  <statistic center="0.5 0 0.9" extent="1.6"/>
  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <rgba haze="0.15 0.25 0.35 1"/>
    <global azimuth="150" elevation="-25"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512" height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
      markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5" reflectance="0.2"/>
    <material name="wood" rgba="0.62 0.45 0.3 1"/>
    <material name="metal" rgba="0.55 0.57 0.6 1" specular="0.6"/>
    <material name="red" rgba="0.85 0.2 0.15 1"/>
    <material name="green" rgba="0.2 0.7 0.3 1"/>
    <material name="yellow" rgba="0.95 0.8 0.2 1"/>
  </asset>

  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <light pos="1.5 -1.5 2.5" dir="-0.5 0.5 -1" diffuse="0.3 0.3 0.3"/>
    <geom name="floor" size="0 0 0.05" type="plane" material="groundplane"/>
    <body name="table" pos="0.75 0 0">
      <geom name="table_top" type="box" size="0.4 0.6 0.02" pos="0 0 0.73" material="wood"/>
      <geom type="box" size="0.025 0.025 0.355" pos="0.35 0.55 0.355" material="metal"/>
      <geom type="box" size="0.025 0.025 0.355" pos="0.35 -0.55 0.355" material="metal"/>
      <geom type="box" size="0.025 0.025 0.355" pos="-0.35 0.55 0.355" material="metal"/>
      <geom type="box" size="0.025 0.025 0.355" pos="-0.35 -0.55 0.355" material="metal"/>
    </body>
  </worldbody>
</mujoco>
