<!-- Humanoid upper body in the spirit of KIT's ARMAR robots, built from primitive geoms.
     See README.md for frames, joint ranges and how the model was made. -->
<mujoco model="humanoid">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>

  <default>
    <default class="humanoid">
      <joint damping="0.5" armature="0.05" frictionloss="0.02"/>
      <position dampratio="1" inheritrange="1"/>
      <site group="4" rgba="1 0.3 0.3 1" size="0.01"/>
      <default class="visual">
        <geom type="capsule" contype="0" conaffinity="0" group="2" density="0" material="shell"/>
      </default>
      <default class="collision">
        <geom type="capsule" group="3" rgba="0.5 0.6 0.7 0.4" condim="3" friction="1 0.005 0.0001"/>
        <default class="finger_pad">
          <geom type="box" condim="4" friction="1.5 0.01 0.001" solimp="0.95 0.99 0.001"/>
        </default>
      </default>
      <default class="shoulder">
        <joint armature="0.2" damping="2"/>
        <position kp="400" forcerange="-80 80"/>
      </default>
      <default class="elbow">
        <joint armature="0.1" damping="1.5"/>
        <position kp="300" forcerange="-50 50"/>
      </default>
      <default class="wrist">
        <joint armature="0.05" damping="0.5"/>
        <position kp="100" forcerange="-15 15"/>
      </default>
      <default class="neck">
        <joint armature="0.02" damping="0.5"/>
        <position kp="50" forcerange="-10 10"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="shell" rgba="0.88 0.89 0.91 1" specular="0.4" shininess="0.5"/>
    <material name="dark" rgba="0.18 0.2 0.23 1" specular="0.3"/>
    <material name="joint" rgba="0.25 0.45 0.75 1" specular="0.5"/>
    <material name="eye" rgba="0.1 0.1 0.12 1" specular="0.9"/>
  </asset>

  <worldbody>
    <body name="base" childclass="humanoid">
      <geom name="base_col" class="collision" type="box" size="0.25 0.25 0.1" pos="-0.05 0 0.1"/>
      <geom class="collision" type="cylinder" size="0.1 0.37" pos="0 0 0.53"/>
      <geom class="visual" type="box" size="0.25 0.25 0.1" pos="-0.05 0 0.1" material="dark"/>
      <geom class="visual" type="cylinder" size="0.1 0.37" pos="0 0 0.53" material="dark"/>

      <body name="torso" pos="0 0 1.05">
        <geom name="torso_col" class="collision" type="box" size="0.11 0.15 0.22"/>
        <geom class="visual" type="box" size="0.11 0.15 0.22"/>
        <geom class="visual" type="box" size="0.112 0.1 0.05" pos="0 0 0.1" material="dark"/>
        <geom class="visual" type="capsule" size="0.05" fromto="0 -0.2 0.15 0 0.2 0.15" material="joint"/>

        <body name="head_yaw_link" pos="0 0 0.25" gravcomp="1">
          <joint name="head_yaw_joint" class="neck" axis="0 0 1" range="-1.2 1.2"/>
          <geom class="visual" type="cylinder" size="0.035 0.03" pos="0 0 0.01" material="joint"/>
          <geom class="collision" type="cylinder" size="0.035 0.03" pos="0 0 0.01"/>
          <body name="head" pos="0 0 0.06" gravcomp="1">
            <joint name="head_pitch_joint" class="neck" axis="0 1 0" range="-0.5 0.8"/>
            <geom name="head_col" class="collision" type="sphere" size="0.1" pos="0.01 0 0.08"/>
            <geom class="visual" type="sphere" size="0.1" pos="0.01 0 0.08"/>
            <geom class="visual" type="box" size="0.02 0.075 0.025" pos="0.09 0 0.09" material="eye"/>
            <camera name="head_camera" pos="0.11 0 0.09" xyaxes="0 -1 0 0.45 0 0.89" fovy="60"/>
          </body>
        </body>

        <!-- Left arm: 3-DoF shoulder, elbow, forearm roll, 2-DoF wrist; hand with fixed fingers. -->
        <body name="left_upper_arm" pos="0 0.22 0.15" gravcomp="1">
          <joint name="left_shoulder_pitch_joint" class="shoulder" axis="0 -1 0" range="-0.9 3.0"/>
          <joint name="left_shoulder_roll_joint" class="shoulder" axis="1 0 0" range="-0.2 2.6"/>
          <joint name="left_shoulder_yaw_joint" class="shoulder" axis="0 0 1" range="-1.6 1.6"/>
          <geom class="visual" type="sphere" size="0.06" material="joint"/>
          <geom class="visual" size="0.045" fromto="0 0 -0.03 0 0 -0.29"/>
          <geom name="left_upper_arm_col" class="collision" size="0.045" fromto="0 0 -0.06 0 0 -0.26"/>
          <body name="left_forearm" pos="0 0 -0.32" gravcomp="1">
            <joint name="left_elbow_joint" class="elbow" axis="0 -1 0" range="0 2.5"/>
            <joint name="left_forearm_roll_joint" class="wrist" axis="0 0 1" range="-1.8 1.8"/>
            <geom class="visual" type="sphere" size="0.05" material="joint"/>
            <geom class="visual" size="0.04" fromto="0 0 -0.03 0 0 -0.25"/>
            <geom name="left_forearm_col" class="collision" size="0.04" fromto="0 0 -0.06 0 0 -0.22"/>
            <body name="left_wrist" pos="0 0 -0.28" gravcomp="1">
              <joint name="left_wrist_pitch_joint" class="wrist" axis="0 -1 0" range="-1.2 1.2"/>
              <joint name="left_wrist_yaw_joint" class="wrist" axis="1 0 0" range="-0.6 0.6"/>
              <geom class="visual" type="sphere" size="0.035" material="joint"/>
              <geom class="collision" type="sphere" size="0.03"/>
              <body name="left_hand" pos="0 0 -0.045" gravcomp="1">
                <site name="left_wrist_ft_site" type="cylinder" size="0.03 0.005"/>
                <geom class="visual" type="cylinder" size="0.032 0.008" pos="0 0 -0.004" material="dark"/>
                <geom class="visual" type="box" size="0.045 0.02 0.035" pos="0 0 -0.045"/>
                <geom class="visual" type="box" size="0.008 0.012 0.035" pos="0.035 0 -0.115" material="dark"/>
                <geom class="visual" type="box" size="0.008 0.012 0.035" pos="-0.035 0 -0.115" material="dark"/>
                <geom name="left_palm_col" class="collision" type="box" size="0.045 0.02 0.035" pos="0 0 -0.045"/>
                <geom name="left_finger_a_col" class="finger_pad" size="0.008 0.012 0.035" pos="0.035 0 -0.115"/>
                <geom name="left_finger_b_col" class="finger_pad" size="0.008 0.012 0.035" pos="-0.035 0 -0.115"/>
                <site name="left_hand_site" pos="0 0 -0.11" zaxis="0 0 -1"/>
              </body>
            </body>
          </body>
        </body>

        <!-- Right arm: the left arm mirrored in the x-z plane (roll and yaw axes flipped). -->
        <body name="right_upper_arm" pos="0 -0.22 0.15" gravcomp="1">
          <joint name="right_shoulder_pitch_joint" class="shoulder" axis="0 -1 0" range="-0.9 3.0"/>
          <joint name="right_shoulder_roll_joint" class="shoulder" axis="-1 0 0" range="-0.2 2.6"/>
          <joint name="right_shoulder_yaw_joint" class="shoulder" axis="0 0 -1" range="-1.6 1.6"/>
          <geom class="visual" type="sphere" size="0.06" material="joint"/>
          <geom class="visual" size="0.045" fromto="0 0 -0.03 0 0 -0.29"/>
          <geom name="right_upper_arm_col" class="collision" size="0.045" fromto="0 0 -0.06 0 0 -0.26"/>
          <body name="right_forearm" pos="0 0 -0.32" gravcomp="1">
            <joint name="right_elbow_joint" class="elbow" axis="0 -1 0" range="0 2.5"/>
            <joint name="right_forearm_roll_joint" class="wrist" axis="0 0 -1" range="-1.8 1.8"/>
            <geom class="visual" type="sphere" size="0.05" material="joint"/>
            <geom class="visual" size="0.04" fromto="0 0 -0.03 0 0 -0.25"/>
            <geom name="right_forearm_col" class="collision" size="0.04" fromto="0 0 -0.06 0 0 -0.22"/>
            <body name="right_wrist" pos="0 0 -0.28" gravcomp="1">
              <joint name="right_wrist_pitch_joint" class="wrist" axis="0 -1 0" range="-1.2 1.2"/>
              <joint name="right_wrist_yaw_joint" class="wrist" axis="-1 0 0" range="-0.6 0.6"/>
              <geom class="visual" type="sphere" size="0.035" material="joint"/>
              <geom class="collision" type="sphere" size="0.03"/>
              <body name="right_hand" pos="0 0 -0.045" gravcomp="1">
                <site name="right_wrist_ft_site" type="cylinder" size="0.03 0.005"/>
                <geom class="visual" type="cylinder" size="0.032 0.008" pos="0 0 -0.004" material="dark"/>
                <geom class="visual" type="box" size="0.045 0.02 0.035" pos="0 0 -0.045"/>
                <geom class="visual" type="box" size="0.008 0.012 0.035" pos="0.035 0 -0.115" material="dark"/>
                <geom class="visual" type="box" size="0.008 0.012 0.035" pos="-0.035 0 -0.115" material="dark"/>
                <geom name="right_palm_col" class="collision" type="box" size="0.045 0.02 0.035" pos="0 0 -0.045"/>
                <geom name="right_finger_a_col" class="finger_pad" size="0.008 0.012 0.035" pos="0.035 0 -0.115"/>
                <geom name="right_finger_b_col" class="finger_pad" size="0.008 0.012 0.035" pos="-0.035 0 -0.115"/>
                <site name="right_hand_site" pos="0 0 -0.11" zaxis="0 0 -1"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <exclude body1="torso" body2="left_upper_arm"/>
    <exclude body1="torso" body2="right_upper_arm"/>
    <exclude body1="torso" body2="head_yaw_link"/>
    <exclude body1="torso" body2="head"/>
    <exclude body1="left_forearm" body2="left_hand"/>
    <exclude body1="right_forearm" body2="right_hand"/>
  </contact>

  <actuator>
    <position name="head_yaw" class="neck" joint="head_yaw_joint"/>
    <position name="head_pitch" class="neck" joint="head_pitch_joint"/>
    <position name="left_shoulder_pitch" class="shoulder" joint="left_shoulder_pitch_joint"/>
    <position name="left_shoulder_roll" class="shoulder" joint="left_shoulder_roll_joint"/>
    <position name="left_shoulder_yaw" class="shoulder" joint="left_shoulder_yaw_joint"/>
    <position name="left_elbow" class="elbow" joint="left_elbow_joint"/>
    <position name="left_forearm_roll" class="wrist" joint="left_forearm_roll_joint"/>
    <position name="left_wrist_pitch" class="wrist" joint="left_wrist_pitch_joint"/>
    <position name="left_wrist_yaw" class="wrist" joint="left_wrist_yaw_joint"/>
    <position name="right_shoulder_pitch" class="shoulder" joint="right_shoulder_pitch_joint"/>
    <position name="right_shoulder_roll" class="shoulder" joint="right_shoulder_roll_joint"/>
    <position name="right_shoulder_yaw" class="shoulder" joint="right_shoulder_yaw_joint"/>
    <position name="right_elbow" class="elbow" joint="right_elbow_joint"/>
    <position name="right_forearm_roll" class="wrist" joint="right_forearm_roll_joint"/>
    <position name="right_wrist_pitch" class="wrist" joint="right_wrist_pitch_joint"/>
    <position name="right_wrist_yaw" class="wrist" joint="right_wrist_yaw_joint"/>
  </actuator>

  <sensor>
    <force name="left_wrist_force" site="left_wrist_ft_site"/>
    <torque name="left_wrist_torque" site="left_wrist_ft_site"/>
    <force name="right_wrist_force" site="right_wrist_ft_site"/>
    <torque name="right_wrist_torque" site="right_wrist_ft_site"/>
  </sensor>

  <keyframe>
    <key name="home"
      qpos="0 0  0.4 0.15 0 1.3 0 0 0  0.4 0.15 0 1.3 0 0 0"
      ctrl="0 0  0.4 0.15 0 1.3 0 0 0  0.4 0.15 0 1.3 0 0 0"/>
  </keyframe>
</mujoco>
