<!--
  Int2Bot: 2-DOF (ankle, knee) leg robot that mirrors human squats.
  Source: Beckerle et al., "Implementation, Control and User-Feedback of the Int2Bot ...",
  (seed 003), Table III. Every figure and its source: README.md (model card).

  Convention (natural, DESIGN.md): both hinges rotate about the world y axis, angles in rad.
    ankle: +y axis, q = 0 shank upright, q > 0 shank tilted forward (+x) = dorsiflexion.
    knee:  -y axis, q = 0 straight leg,   q > 0 thigh folds backward = flexion.
  The seed's angles are psi = pi - q_ankle and phi = q_knee (experiments/int2bot/rig.py converts).
-->
<mujoco model="int2bot">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="int2bot">
      <joint type="hinge" limited="true"/>
      <geom contype="0" conaffinity="0" group="2"/>
      <default class="link">
        <geom type="capsule" size="0.035" rgba="0.85 0.75 0.65 1"/>
      </default>
      <default class="hardware">
        <geom rgba="0.25 0.25 0.28 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- The foot is bolted to the ground: no joint, no dynamics. -->
    <body name="foot" pos="0 0 0" childclass="int2bot">
      <geom name="foot_plate" class="hardware" type="box" size="0.13 0.05 0.02" pos="0.05 0 0.02"/>
      <geom name="ankle_housing" class="hardware" type="cylinder" size="0.04 0.045" pos="0 0 0.08" euler="1.5707963 0 0"/>

      <!-- Shank: mass and COM distance from Table III; inertia about the COM is what Table III's
           reduced inertia I_a (16.939 printed, read as 0.16939 kg m^2, README.md) leaves after
           m_s l_s'^2, drive-train share included (estimate); armature 0. Friction: eq. (4) read as
           motor-shaft torques over the joint speed, x i = 50 (README.md); rig.py sets all of these. -->
      <body name="shank" pos="0 0 0.08">
        <joint name="ankle" axis="0 1 0" range="-0.35 1.05" armature="0" damping="0.21486" frictionloss="2.01"/>
        <inertial pos="0 0 0.4557" mass="0.8001" diaginertia="0.0032392 0.0032392 0.0008"/>
        <geom name="shank_link" class="link" fromto="0 0 0 0 0 0.6"/>
        <site name="ankle_site" pos="0 0 0" size="0.01"/>

        <!-- Thigh: mass, COM distance and inertia about the COM from Table III; the knee rotor
             inertia I_rt is joint armature. -->
        <body name="thigh" pos="0 0 0.6">
          <joint name="knee" axis="0 -1 0" range="-0.0349 2.4086" armature="0.0305" damping="0.020626" frictionloss="0.216"/>
          <inertial pos="0 0 0.3411" mass="0.2054" diaginertia="0.0062 0.0062 0.0004"/>
          <geom name="knee_housing" class="hardware" type="cylinder" size="0.045 0.05" euler="1.5707963 0 0"/>
          <geom name="thigh_link" class="link" fromto="0 0 0 0 0 0.6"/>
          <site name="knee_site" pos="0 0 0" size="0.01"/>
          <site name="hip_site" pos="0 0 0.6" size="0.01"/>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- Link-side torque commands [N m]; the drive-train limits (power, peak torque) are device
       physics in leg_testbench.actuators, so ctrlrange here is only a hard bound. -->
  <actuator>
    <motor name="ankle_torque" joint="ankle" gear="1" ctrlrange="-300 300"/>
    <motor name="knee_torque" joint="knee" gear="1" ctrlrange="-20 20"/>
  </actuator>

  <sensor>
    <jointpos name="ankle_angle" joint="ankle"/>
    <jointpos name="knee_angle" joint="knee"/>
    <jointvel name="ankle_velocity" joint="ankle"/>
    <jointvel name="knee_velocity" joint="knee"/>
    <actuatorfrc name="ankle_actuator_torque" actuator="ankle_torque"/>
    <actuatorfrc name="knee_actuator_torque" actuator="knee_torque"/>
  </sensor>
</mujoco>
