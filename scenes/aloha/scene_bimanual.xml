<!-- Bimanual on ALOHA: a bar held between the two grippers (thesis fig. 5.9 on a real robot's
     model). The welds hold the bar at the grippers' home poses: the right arm must keep its
     pose in the left gripper's frame (CC-MP) or the bar pulls on both. -->
<mujoco model="aloha bimanual">
  <include file="robot.xml"/>
  <statistic center="0 0.5 0.2" extent="1.0"/>

  <worldbody>
    <body name="carried_board" pos="0 0.5 0.30823">
      <freejoint name="carried_board_joint"/>
      <!-- explicit: gym-aloha's compiler takes inertia from geom groups 4-5 only -->
      <inertial pos="0 0 0" mass="0.1" diaginertia="1e-3 1e-3 1e-5"/>
      <geom name="carried_board_geom" type="capsule" size="0.012" fromto="-0.17 0 0 0.17 0 0"
        rgba="0.62 0.45 0.3 1"/>
      <site name="carried_board_center" size="0.01" rgba="0 0 1 0.5"/>
    </body>
  </worldbody>

  <contact>
    <exclude body1="carried_board" body2="vx300s_left/gripper_link"/>
    <exclude body1="carried_board" body2="vx300s_left/left_finger_link"/>
    <exclude body1="carried_board" body2="vx300s_left/right_finger_link"/>
    <exclude body1="carried_board" body2="vx300s_right/gripper_link"/>
    <exclude body1="carried_board" body2="vx300s_right/left_finger_link"/>
    <exclude body1="carried_board" body2="vx300s_right/right_finger_link"/>
  </contact>

  <equality>
    <!-- the bar's pose in each gripper link's frame at home -->
    <weld name="left_grasp" body1="vx300s_left/gripper_link" body2="carried_board"
      relpose="0.3169 0 -0.01875 0.99875 0 0.04998 0"/>
    <weld name="right_grasp" body1="vx300s_right/gripper_link" body2="carried_board"
      relpose="0.3169 0 -0.01875 0 -0.04998 0 -0.99875"/>
  </equality>

  <keyframe>
    <key name="home" qpos="0 -0.96 1.16 0 -0.3 0 0.024 -0.024  0 -0.96 1.16 0 -0.3 0 0.024 -0.024  0 0.5 0.30823 1 0 0 0"
      ctrl="0 -0.96 1.16 0 -0.3 0 0.024 -0.024  0 -0.96 1.16 0 -0.3 0 0.024 -0.024"/>
  </keyframe>
</mujoco>
