<!-- ALOHA's two arms on the table of gym-aloha's scene, position servos on every joint.
     scene.xml, vx300s_*.xml and the meshes come from the gym-aloha package (see robot.toml). -->
<mujoco>
  <include file="scene.xml"/>
  <include file="vx300s_dependencies.xml"/>
  <option timestep="0.002" integrator="implicitfast"/>

  <worldbody>
    <include file="vx300s_left.xml"/>
    <include file="vx300s_right.xml"/>
  </worldbody>

  <!-- The servos of gym-aloha's bimanual models (ranges, gains and force limits), named. -->
  <actuator>
    <position name="left_waist" joint="vx300s_left/waist" ctrlrange="-3.14158 3.14158" kp="800" forcerange="-150 150"/>
    <position name="left_shoulder" joint="vx300s_left/shoulder" ctrlrange="-1.85005 1.25664" kp="1600" forcerange="-300 300"/>
    <position name="left_elbow" joint="vx300s_left/elbow" ctrlrange="-1.76278 1.6057" kp="800" forcerange="-100 100"/>
    <position name="left_forearm_roll" joint="vx300s_left/forearm_roll" ctrlrange="-3.14158 3.14158" kp="10" forcerange="-100 100"/>
    <position name="left_wrist_angle" joint="vx300s_left/wrist_angle" ctrlrange="-1.8675 2.23402" kp="50"/>
    <position name="left_wrist_rotate" joint="vx300s_left/wrist_rotate" ctrlrange="-3.14158 3.14158" kp="20"/>
    <position name="left_finger_left" joint="vx300s_left/left_finger" ctrlrange="0.021 0.057" kp="200"/>
    <position name="left_finger_right" joint="vx300s_left/right_finger" ctrlrange="-0.057 -0.021" kp="200"/>
    <position name="right_waist" joint="vx300s_right/waist" ctrlrange="-3.14158 3.14158" kp="800" forcerange="-150 150"/>
    <position name="right_shoulder" joint="vx300s_right/shoulder" ctrlrange="-1.85005 1.25664" kp="1600" forcerange="-300 300"/>
    <position name="right_elbow" joint="vx300s_right/elbow" ctrlrange="-1.76278 1.6057" kp="800" forcerange="-100 100"/>
    <position name="right_forearm_roll" joint="vx300s_right/forearm_roll" ctrlrange="-3.14158 3.14158" kp="10" forcerange="-100 100"/>
    <position name="right_wrist_angle" joint="vx300s_right/wrist_angle" ctrlrange="-1.8675 2.23402" kp="50"/>
    <position name="right_wrist_rotate" joint="vx300s_right/wrist_rotate" ctrlrange="-3.14158 3.14158" kp="20"/>
    <position name="right_finger_left" joint="vx300s_right/left_finger" ctrlrange="0.021 0.057" kp="200"/>
    <position name="right_finger_right" joint="vx300s_right/right_finger" ctrlrange="-0.057 -0.021" kp="200"/>
  </actuator>
</mujoco>
