<!-- Geyer & Herr (2010) planar seven-segment human walker (see README.md for every figure's source).

     Segments (reference geyer_herr_2010.md §4.1): HAT, thighs, shanks, feet. Root: slide x, slide z,
     hinge pitch (planar). Joints are natural: hip and knee flexion positive, ankle dorsiflexion
     positive, 0 = upright with the foot at right angles; experiments.rigs.gh2010_walker.to_gh converts
     to Geyer-Herr inner angles. With contact="mujoco" only the ball and heel spheres touch the ground;
     with contact="gh" (default) the rig's GHGroundContact device applies reference §4.2's
     spring-damper/stick-slip forces at the ball and heel points (sites *_ball_pt, *_heel_pt on the
     foot line) through the world-frame actuators edit_spec adds. -->
<mujoco model="gh2010_walker">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <joint type="hinge" damping="0" armature="0"/>
    <geom contype="0" conaffinity="0" density="0"/>
    <default class="contact">
      <geom type="sphere" size="0.02" contype="2" conaffinity="1" friction="0.8 0.005 0.0001"
            solref="0.005 1" solimp="0.9 0.95 0.001" rgba="0.2 0.2 0.2 1"/>
    </default>
  </default>

  <worldbody>
    <site name="ground_ref" pos="0 0 0" size="0.005"/>
    <body name="hat" pos="0 0 1.02">
      <joint name="root_x" type="slide" axis="1 0 0"/>
      <joint name="root_z" type="slide" axis="0 0 1"/>
      <joint name="root_pitch" type="hinge" axis="0 1 0"/>
      <inertial pos="0 0 0.35" mass="53.5" diaginertia="3.0 3.0 3.0"/>
      <geom name="hat" type="capsule" fromto="0 0 0.05 0 0 0.8" size="0.12" rgba="0.7 0.7 0.72 1"/>
      <site name="hip" pos="0 0 0" size="0.02"/>

      <body name="l_thigh" pos="0 0.09 0">
        <joint name="l_hip" axis="0 -1 0"/>
        <inertial pos="0 0 -0.2" mass="8.5" diaginertia="0.15 0.15 0.15"/>
        <geom name="l_thigh" type="capsule" fromto="0 0 0 0 0 -0.5" size="0.045" rgba="0.35 0.55 0.8 1"/>
        <body name="l_shank" pos="0 0 -0.5">
          <joint name="l_knee" axis="0 1 0"/>
          <inertial pos="0 0 -0.2" mass="3.5" diaginertia="0.05 0.05 0.05"/>
          <geom name="l_shank" type="capsule" fromto="0 0 0 0 0 -0.5" size="0.035" rgba="0.35 0.55 0.8 1"/>
          <body name="l_foot" pos="0 0 -0.5">
            <joint name="l_ankle" axis="0 -1 0"/>
            <inertial pos="0.02 0 0" mass="1.25" diaginertia="0.005 0.005 0.005"/>
            <geom name="l_foot" type="capsule" fromto="-0.04 0 0 0.16 0 0" size="0.015" rgba="0.35 0.55 0.8 1"/>
            <geom name="l_heel" class="contact" pos="-0.04 0 0"/>
            <geom name="l_ball" class="contact" pos="0.16 0 0"/>
            <site name="l_heel_pt" pos="-0.04 0 0" size="0.005"/>
            <site name="l_ball_pt" pos="0.16 0 0" size="0.005"/>
            <site name="l_foot_ref" pos="0 0 0" size="0.005"/>
            <site name="l_sole" type="box" pos="0.06 0 -0.01" size="0.14 0.05 0.04" rgba="0 0 0 0"/>
          </body>
        </body>
      </body>
      <body name="r_thigh" pos="0 -0.09 0">
        <joint name="r_hip" axis="0 -1 0"/>
        <inertial pos="0 0 -0.2" mass="8.5" diaginertia="0.15 0.15 0.15"/>
        <geom name="r_thigh" type="capsule" fromto="0 0 0 0 0 -0.5" size="0.045" rgba="0.8 0.45 0.35 1"/>
        <body name="r_shank" pos="0 0 -0.5">
          <joint name="r_knee" axis="0 1 0"/>
          <inertial pos="0 0 -0.2" mass="3.5" diaginertia="0.05 0.05 0.05"/>
          <geom name="r_shank" type="capsule" fromto="0 0 0 0 0 -0.5" size="0.035" rgba="0.8 0.45 0.35 1"/>
          <body name="r_foot" pos="0 0 -0.5">
            <joint name="r_ankle" axis="0 -1 0"/>
            <inertial pos="0.02 0 0" mass="1.25" diaginertia="0.005 0.005 0.005"/>
            <geom name="r_foot" type="capsule" fromto="-0.04 0 0 0.16 0 0" size="0.015" rgba="0.8 0.45 0.35 1"/>
            <geom name="r_heel" class="contact" pos="-0.04 0 0"/>
            <geom name="r_ball" class="contact" pos="0.16 0 0"/>
            <site name="r_heel_pt" pos="-0.04 0 0" size="0.005"/>
            <site name="r_ball_pt" pos="0.16 0 0" size="0.005"/>
            <site name="r_foot_ref" pos="0 0 0" size="0.005"/>
            <site name="r_sole" type="box" pos="0.06 0 -0.01" size="0.14 0.05 0.04" rgba="0 0 0 0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="l_hip" joint="l_hip" ctrllimited="false"/>
    <motor name="l_knee" joint="l_knee" ctrllimited="false"/>
    <motor name="l_ankle" joint="l_ankle" ctrllimited="false"/>
    <motor name="r_hip" joint="r_hip" ctrllimited="false"/>
    <motor name="r_knee" joint="r_knee" ctrllimited="false"/>
    <motor name="r_ankle" joint="r_ankle" ctrllimited="false"/>
  </actuator>

  <sensor>
    <touch name="l_touch" site="l_sole"/>
    <touch name="r_touch" site="r_sole"/>
  </sensor>
</mujoco>
