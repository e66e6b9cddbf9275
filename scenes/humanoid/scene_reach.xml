<!-- Reach: pass a long rod through the gaps of a ladder standing on the table (thesis fig. 3.8/3.10). -->
<mujoco model="humanoid reach">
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
    <!-- Ladder in the y-z plane, 0.3 m past the table's near edge, its middle gap (site gap_center)
         within the right hand's reach; gaps between rungs 0.12 m. -->
    <body name="ladder" pos="0.65 -0.15 0.75">
      <geom name="ladder_rail_left" type="box" size="0.015 0.015 0.3" pos="0 0.22 0.3" material="metal"/>
      <geom name="ladder_rail_right" type="box" size="0.015 0.015 0.3" pos="0 -0.22 0.3" material="metal"/>
      <geom name="ladder_rung_0" type="capsule" size="0.012" fromto="0 -0.22 0.08 0 0.22 0.08" material="metal"/>
      <geom name="ladder_rung_1" type="capsule" size="0.012" fromto="0 -0.22 0.22 0 0.22 0.22" material="metal"/>
      <geom name="ladder_rung_2" type="capsule" size="0.012" fromto="0 -0.22 0.36 0 0.22 0.36" material="metal"/>
      <geom name="ladder_rung_3" type="capsule" size="0.012" fromto="0 -0.22 0.5 0 0.22 0.5" material="metal"/>
      <site name="gap_center" pos="0 0 0.29" size="0.01" rgba="0 1 0 0.5"/>
    </body>
    <!-- Long object: a 0.4 m rod lying on the table along y. -->
    <body name="rod" pos="0.5 0 0.768">
      <freejoint name="rod_joint"/>
      <geom name="rod_geom" type="capsule" size="0.018" fromto="0 -0.2 0 0 0.2 0" material="red" density="600"
        friction="1 0.01 0.001"/>
    </body>
  </worldbody>
</mujoco>
