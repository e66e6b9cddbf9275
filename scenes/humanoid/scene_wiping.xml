<!-- Wiping: a sponge held in the right hand and a board that moves and tilts (mocap body). -->
<mujoco model="humanoid wiping">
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
    <!-- Move and tilt the board by writing data.mocap_pos / data.mocap_quat. -->
    <body name="wiping_board" mocap="true" pos="0.7 -0.1 0.85">
      <geom name="wiping_board_geom" type="box" size="0.3 0.4 0.01" rgba="0.95 0.95 0.95 1"
        friction="0.6 0.005 0.0001"/>
      <geom type="cylinder" size="0.02 0.42" pos="0 0 -0.43" contype="0" conaffinity="0" material="metal"/>
      <site name="board_center" pos="0 0 0.01" size="0.01" rgba="0 0 1 0.5"/>
    </body>
    <!-- Sponge tool, welded to the right hand (equality "sponge_grasp"); pose = hand pose at home. -->
    <body name="sponge" pos="0.57884 -0.28621 0.96911" quat="0.65813 -0.06747 -0.74917 0.03259">
      <freejoint name="sponge_joint"/>
      <geom name="sponge_geom" type="box" size="0.026 0.045 0.025" material="yellow" density="100"
        friction="0.8 0.01 0.001"/>
    </body>
  </worldbody>

  <contact>
    <exclude body1="sponge" body2="right_hand"/>
  </contact>

  <equality>
    <weld name="sponge_grasp" body1="right_hand" body2="sponge" relpose="0 0 -0.135 1 0 0 0" solref="0.005 1"/>
  </equality>
</mujoco>
