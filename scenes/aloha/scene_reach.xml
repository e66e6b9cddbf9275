<!-- Reach on ALOHA: both arms over the table, a cube to reach between them. -->
<mujoco model="aloha reach">
  <include file="robot.xml"/>
  <statistic center="0 0.5 0.2" extent="1.0"/>

  <worldbody>
    <body name="cube" pos="0 0.5 0.02">
      <freejoint name="cube_joint"/>
      <!-- explicit: gym-aloha's compiler takes inertia from geom groups 4-5 only -->
      <inertial pos="0 0 0" mass="0.05" diaginertia="1.3e-5 1.3e-5 1.3e-5"/>
      <geom name="cube_geom" type="box" size="0.02 0.02 0.02" rgba="0.85 0.2 0.15 1"
        condim="4" friction="1 0.005 0.0001"/>
    </body>
  </worldbody>

  <keyframe>
    <!-- gym-aloha's start posture (both arms raised, grippers half open), the cube at rest -->
    <key name="home" qpos="0 -0.96 1.16 0 -0.3 0 0.024 -0.024  0 -0.96 1.16 0 -0.3 0 0.024 -0.024  0 0.5 0.02 1 0 0 0"
      ctrl="0 -0.96 1.16 0 -0.3 0 0.024 -0.024  0 -0.96 1.16 0 -0.3 0 0.024 -0.024"/>
  </keyframe>
</mujoco>
