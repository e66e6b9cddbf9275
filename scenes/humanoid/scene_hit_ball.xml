<!-- Hit a ball: a 2.6 m x 2.0 m table with borders and a ball of 5 cm radius (thesis sec. 4.4.4:
     "the ball has radius 5 cm"; the thesis gives no mass), fig. 4.8. -->
<mujoco model="humanoid hit_ball">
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
    <!-- Table top surface at z = 0.75 m, near edge at x = 0.35 m; borders 4 cm high. -->
    <body name="ball_table" pos="1.65 0 0">
      <geom name="ball_table_top" type="box" size="1.3 1.0 0.02" pos="0 0 0.73" rgba="0.1 0.45 0.25 1"
        friction="0.6 0.005 0.001"/>
      <geom name="border_near" type="box" size="1.33 0.015 0.02" pos="0 -1.015 0.77" material="wood"/>
      <geom name="border_far" type="box" size="1.33 0.015 0.02" pos="0 1.015 0.77" material="wood"/>
      <geom name="border_left" type="box" size="0.015 1.0 0.02" pos="-1.315 0 0.77" material="wood"/>
      <geom name="border_right" type="box" size="0.015 1.0 0.02" pos="1.315 0 0.77" material="wood"/>
      <geom type="box" size="0.04 0.04 0.355" pos="1.2 0.9 0.355" material="metal"/>
      <geom type="box" size="0.04 0.04 0.355" pos="1.2 -0.9 0.355" material="metal"/>
      <geom type="box" size="0.04 0.04 0.355" pos="-1.2 0.9 0.355" material="metal"/>
      <geom type="box" size="0.04 0.04 0.355" pos="-1.2 -0.9 0.355" material="metal"/>
    </body>
    <!-- Ball: radius 5 cm, centre 0.80 m high, resting on the table top. Rolling friction 1 mm
         (ball and table): a rolling ball slows by about 0.085 m/s^2. -->
    <body name="ball" pos="0.65 -0.25 0.8">
      <freejoint name="ball_joint"/>
      <geom name="ball_geom" type="sphere" size="0.05" mass="0.16" rgba="0.95 0.95 0.9 1" condim="6"
        friction="0.6 0.005 0.001"/>
    </body>
  </worldbody>
</mujoco>
