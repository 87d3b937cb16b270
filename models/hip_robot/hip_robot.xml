<!--
  Hip robot (seed 004, Cleveland State University): a vertical ballscrew drive-stage carrying a
  rotary drive-stage, walking a passive transfemoral prosthesis (Mauch-type hydraulic knee,
  load cell in the shank, Flex-Foot-type keel foot). Every figure and its source: README.md.
  Geometry and masses here are the rig's defaults; experiments/rigs/hip_robot.py edits them
  from its parameters before compiling (keep the two in step).

  Conventions (natural, DESIGN.md): x forward, z up, sagittal plane x-z.
    vertical: slide along +z [m], 0 = carriage at the top limit switch, range 12 in downwards.
    thigh:    hinge about -y [rad], > 0 = thigh flexed forward (hip flexion).
    knee:     hinge about +y [rad], > 0 = knee flexion; 0 = the extension stop.
    heel_keel / forefoot_keel: hinges about +y [rad], keel deflection (springs rest at 0).
  The seed's vertical coordinate (ballscrew radians, > 0 lowers the hip) is converted in
  experiments/rigs/hip_robot.py (to_seed_vertical / from_seed_vertical).
-->
<mujoco model="hip_robot">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="hip_robot">
      <geom contype="0" conaffinity="0" group="2"/>
      <default class="hardware">
        <geom rgba="0.3 0.32 0.36 1"/>
      </default>
      <default class="prosthesis">
        <geom rgba="0.75 0.75 0.78 1"/>
      </default>
      <default class="sole">
        <!-- the only colliding geoms: the keels' soles on the treadmill belt -->
        <geom type="capsule" size="0.012" contype="1" conaffinity="1" condim="3" group="3"
              friction="1 0.005 0.0001" solref="0.004 1" rgba="0.2 0.2 0.2 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- frame: welded steel tubing, fixed (picture only) -->
    <body name="frame" childclass="hip_robot">
      <geom name="frame_post" class="hardware" type="box" size="0.04 0.04 0.75" pos="-0.25 0.25 0.75"/>
      <geom name="frame_beam" class="hardware" type="box" size="0.04 0.2 0.04" pos="-0.25 0.1 1.45"/>
      <geom name="rail" class="hardware" type="box" size="0.02 0.03 0.25" pos="-0.12 0.1 1.0"/>
    </body>

    <!-- linear drive-stage carriage: ballscrew slide, 12 in travel below the top switch.
         armature = reflected motor + screw inertia eta J (2 pi / l)^2 (eq. 2.5, Table IV) -->
    <body name="carriage" pos="0 0 1.1" childclass="hip_robot">
      <joint name="vertical" type="slide" axis="0 0 1" range="-0.3048 0" armature="308.4" frictionloss="20"/>
      <inertial pos="-0.05 0.08 0" mass="20" diaginertia="0.4 0.4 0.3"/>
      <geom name="carriage_plate" class="hardware" type="box" size="0.06 0.02 0.1" pos="-0.08 0.1 0"/>

      <!-- rotary drive-stage output (80:1): armature = J0 + n^2 Jm, damping b (eq. 2.6, Table V) -->
      <body name="rotary">
        <joint name="thigh" type="hinge" axis="0 -1 0" range="-1.5708 1.5708" armature="1.5" damping="9.75"/>
        <!-- the stage output's own inertia is in J0 (armature): the picture has no mass -->
        <geom name="rotary_stage" class="hardware" type="cylinder" size="0.07 0.03" pos="0 0.05 0" euler="1.5707963 0 0" mass="0"/>

        <!-- socket, thigh adapter and the knee unit's upper frame -->
        <body name="socket">
          <inertial pos="0 0 -0.25" mass="1.0" diaginertia="0.012 0.012 0.002"/>
          <geom name="socket" class="prosthesis" type="capsule" size="0.05" fromto="0 0 -0.05 0 0 -0.3"/>
          <geom name="thigh_pylon" class="prosthesis" type="capsule" size="0.02" fromto="0 0 -0.3 0 0 -0.43"/>

          <!-- single-axis knee: extension stop at 0 (range), extension-assist spring (stiffness,
               preloaded: springref past the stop); stiff bumper at the stop (solreflimit 5 ms);
               socket flexion: experiments/rigs/hip_robot.py rotates this body (socket_flexion).
               The hydraulic damper is the device leg_testbench.prosthesis -->
          <body name="shank" pos="0 0 -0.43" quat="0.999048 0 0.043619 0">
            <joint name="knee" type="hinge" axis="0 1 0" range="0 2.1" stiffness="7.5" springref="-0.2" damping="0.0" solreflimit="0.005 1"/>
            <inertial pos="0 0 -0.15" mass="0.85" diaginertia="0.008 0.008 0.0008"/>
            <geom name="knee_unit" class="prosthesis" type="box" size="0.035 0.035 0.05" pos="0 0 -0.05"/>
            <geom name="shank_pylon" class="prosthesis" type="capsule" size="0.015" fromto="0 0 -0.1 0 0 -0.25"/>

            <!-- load cell on its bracket between knee and foot; site z along the shank (up) -->
            <body name="load_cell" pos="0 0 -0.25">
              <inertial pos="0 0 -0.02" mass="0.35" diaginertia="0.0002 0.0002 0.0002"/>
              <geom name="load_cell" class="hardware" type="cylinder" size="0.03 0.02" pos="0 0 -0.02"/>
              <site name="load_cell" pos="0 0 0" size="0.01"/>
              <geom name="lower_pylon" class="prosthesis" type="capsule" size="0.015" fromto="0 0 -0.04 0 0 -0.18"/>

              <!-- foot: pylon attachment at the ankle point, 0.07 m above the sole -->
              <body name="foot" pos="0 0 -0.18">
                <inertial pos="0.02 0 -0.03" mass="0.2" diaginertia="0.0004 0.0004 0.0002"/>
                <geom name="foot_adapter" class="prosthesis" type="box" size="0.03 0.025 0.02" pos="0 0 -0.02"/>
                <site name="ankle" pos="0 0 0" size="0.008"/>
                <!-- heel keel: spring-damper segment behind the ankle -->
                <body name="heel_keel" pos="0 0 -0.04">
                  <joint name="heel_keel" type="hinge" axis="0 1 0" range="-0.05 0.6" stiffness="180" damping="0.23"/>
                  <inertial pos="-0.03 0 -0.015" mass="0.08" diaginertia="0.00003 0.00003 0.00003"/>
                  <geom name="heel_blade" class="prosthesis" type="capsule" size="0.006" fromto="0 0 0 -0.06 0 -0.018"/>
                  <geom name="heel_sole" class="sole" fromto="-0.02 0 -0.018 -0.06 0 -0.018"/>
                </body>
                <!-- forefoot keel: the long blade to the toe -->
                <body name="forefoot_keel" pos="0 0 -0.04">
                  <joint name="forefoot_keel" type="hinge" axis="0 1 0" range="-0.6 0.05" stiffness="845" damping="1.10"/>
                  <inertial pos="0.09 0 -0.015" mass="0.2" diaginertia="0.0002 0.0015 0.0015"/>
                  <geom name="forefoot_blade" class="prosthesis" type="capsule" size="0.006" fromto="0 0 0 0.19 0 -0.018"/>
                  <!-- sole flat to the ball of the foot (130 mm), then the toe spring: the toe tip
                       (190 mm) curls 15 mm up, so late stance rolls over the ball (model card) -->
                  <geom name="forefoot_sole" class="sole" fromto="0.0 0 -0.018 0.13 0 -0.018"/>
                  <geom name="toe_sole" class="sole" fromto="0.13 0 -0.018 0.19 0 -0.003"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <!-- the two keels' soles meet under the ankle: they bend independently -->
    <exclude body1="heel_keel" body2="forefoot_keel"/>
  </contact>

  <actuator>
    <!-- servo amplifiers in torque mode: ctrl = amplifier input voltage, saturated at +-10 V;
         gear = k1 [N/V] (Table IV) and k2 [N m/V] (Table V). forcerange: linear motor max torque
         8.36 N m / 0.0024 m/rad = 3483 N (Tables I, IV); rotary stage max 75 N m (Table II). -->
    <motor name="vertical_amp" joint="vertical" gear="375" ctrlrange="-10 10" forcerange="-3483 3483"/>
    <motor name="rotary_amp" joint="thigh" gear="15" ctrlrange="-10 10" forcerange="-75 75"/>
    <!-- hydraulic knee damper torque [N m], written by leg_testbench.prosthesis.HydraulicKneeDamper -->
    <motor name="knee_damper" joint="knee" gear="1" ctrllimited="false"/>
  </actuator>

  <sensor>
    <!-- load cell: force of the shank on the load-cell body (and everything below it), site axes -->
    <force name="load_cell_force" site="load_cell"/>
  </sensor>
</mujoco>
