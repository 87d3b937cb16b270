<!-- Robotic running foot for shoe testing (seed 000, Fig. 2): 5 DOF, Bowden-cable driven ankle and MTPJ.
     Every figure and its source: README.md in this folder. The rig definition
     (experiments/rigs/running_foot.py) applies the shoe, cable and drive parameters before compiling.

     Kinematics: the seed's 3-DOF shank mechanism (two parallel translations + axial motion) as the
     equivalent planar chain x - z - pitch with the pitch axis at the ankle: shank_x and shank_z place
     the ankle, shank_pitch sets the shank angle (top forward > 0). shank_z is a series-elastic load axis
     (its servo stiffness is the leg stiffness, README.md). ankle and mtpj: dorsiflexion > 0.
     Transmission: drive pulleys fixed to the ground (ankle_drive, mtpj_drive) coupled to the joints by
     fixed tendons = cables: ta/at (ankle), tex/tfl (MTPJ); one-sided springs with slack (backlash),
     sheath friction set every step by leg_testbench.cable.CableTransmission.
     Sole: 36 pads on slide joints (midsole springs) under heel, midfoot, metatarsal heads and toes. -->
<mujoco model="running_foot">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="rig">
      <geom contype="0" conaffinity="0" rgba="0.6 0.6 0.65 1"/>
    </default>
    <default class="pad">
      <!-- midsole column: slide along the foot z, q > 0 = compression (pad pushed into the sole);
           limited at 80 % of the midsole thickness (bottoming out). Set per shoe by the rig. -->
      <joint type="slide" axis="0 0 1" range="0 0.02" stiffness="1000" damping="10" armature="0.005"
             solreflimit="0.001 1" solimplimit="0.99 0.999 0.001"/>
      <!-- outsole on the belt: a near-rigid contact, so that the compliance is the midsole's spring and
           damper, not MuJoCo's soft contact. priority 1: these parameters, not a mix with the belt's
           default solref 0.02 s (a mix gave 10.5 ms: the pads sank 17 mm into the 20 mm belt box and
           the box's normal flipped). solref 2 x timestep (refsafe), impedance 0.99-0.999. -->
      <geom type="sphere" size="0.008" pos="0 0 -0.017" mass="0.004" contype="2" conaffinity="1"
            condim="3" friction="1 0.005 0.0001" priority="1" solref="0.001 1" solimp="0.99 0.999 0.001"
            rgba="0.2 0.5 0.9 1"/>
    </default>
  </default>

  <worldbody>
    <!-- drive pulleys on the fixed frame, away from the foot (seed §2: "fixed on the ground") -->
    <body name="ankle_drive_pulley" pos="-0.3 0.35 0.9" childclass="rig">
      <joint name="ankle_drive" type="hinge" axis="0 1 0" armature="0.034" damping="0.01"/>
      <geom name="ankle_drive_pulley" type="cylinder" size="0.03 0.01" euler="1.5708 0 0" mass="0.3"/>
    </body>
    <body name="mtpj_drive_pulley" pos="-0.3 0.35 0.75" childclass="rig">
      <joint name="mtpj_drive" type="hinge" axis="0 1 0" armature="0.031" damping="0.01"/>
      <geom name="mtpj_drive_pulley" type="cylinder" size="0.02 0.01" euler="1.5708 0 0" mass="0.2"/>
    </body>

    <!-- shank mechanism: fore-aft carriage, vertical (load) carriage, shank pitch at the ankle -->
    <body name="carriage_x" pos="0 0 0" childclass="rig">
      <joint name="shank_x" type="slide" axis="1 0 0" range="-0.6 0.6" damping="5"/>
      <geom name="carriage_x" type="box" size="0.04 0.04 0.02" pos="0 0.12 0.75" mass="5"/>
      <body name="carriage_z" pos="0 0 0">
        <joint name="shank_z" type="slide" axis="0 0 1" range="-0.1 0.6" damping="5"/>
        <geom name="carriage_z" type="box" size="0.03 0.03 0.03" pos="0 0.09 0.42" mass="4"/>
        <body name="shank" pos="0 0 0">
          <joint name="shank_pitch" type="hinge" axis="0 1 0" range="-1.2 1.2" damping="2"/>
          <geom name="shank_tube" type="capsule" fromto="0 0 0.03 0 0 0.38" size="0.02" mass="1.2"/>
          <geom name="ankle_joint_pulley" type="cylinder" size="0.03 0.012" euler="1.5708 0 0" mass="0.3"/>
          <site name="ankle_site" pos="0 0 0" size="0.005"/>
          <body name="foot" pos="0 0 0">
            <joint name="ankle" type="hinge" axis="0 -1 0" range="-0.8 0.6" damping="0.2" solreflimit="0.001 1"/>
            <inertial pos="0.04 0 -0.045" mass="0.9" diaginertia="0.0008 0.0035 0.0038"/>
            <geom name="foot_body" type="box" size="0.1 0.045 0.02" pos="0.04 0 -0.045"/>
            <geom name="heel" type="cylinder" size="0.035 0.02" pos="-0.03 0 -0.045" euler="1.5708 0 0"/>
            <site name="mtpj_site" pos="0.14 0 -0.05" size="0.005"/>
        <body name="pad_heel_0_0" pos="-0.05 -0.03 -0.07" childclass="pad">
          <joint name="pad_heel_0_0"/>
          <geom name="pad_heel_0_0"/>
        </body>
        <body name="pad_heel_0_1" pos="-0.05 0 -0.07" childclass="pad">
          <joint name="pad_heel_0_1"/>
          <geom name="pad_heel_0_1"/>
        </body>
        <body name="pad_heel_0_2" pos="-0.05 0.03 -0.07" childclass="pad">
          <joint name="pad_heel_0_2"/>
          <geom name="pad_heel_0_2"/>
        </body>
        <body name="pad_heel_1_0" pos="-0.03 -0.03 -0.07" childclass="pad">
          <joint name="pad_heel_1_0"/>
          <geom name="pad_heel_1_0"/>
        </body>
        <body name="pad_heel_1_1" pos="-0.03 0 -0.07" childclass="pad">
          <joint name="pad_heel_1_1"/>
          <geom name="pad_heel_1_1"/>
        </body>
        <body name="pad_heel_1_2" pos="-0.03 0.03 -0.07" childclass="pad">
          <joint name="pad_heel_1_2"/>
          <geom name="pad_heel_1_2"/>
        </body>
        <body name="pad_heel_2_0" pos="-0.01 -0.03 -0.07" childclass="pad">
          <joint name="pad_heel_2_0"/>
          <geom name="pad_heel_2_0"/>
        </body>
        <body name="pad_heel_2_1" pos="-0.01 0 -0.07" childclass="pad">
          <joint name="pad_heel_2_1"/>
          <geom name="pad_heel_2_1"/>
        </body>
        <body name="pad_heel_2_2" pos="-0.01 0.03 -0.07" childclass="pad">
          <joint name="pad_heel_2_2"/>
          <geom name="pad_heel_2_2"/>
        </body>
        <body name="pad_midfoot_3_0" pos="0.01 -0.03 -0.07" childclass="pad">
          <joint name="pad_midfoot_3_0"/>
          <geom name="pad_midfoot_3_0"/>
        </body>
        <body name="pad_midfoot_3_1" pos="0.01 0 -0.07" childclass="pad">
          <joint name="pad_midfoot_3_1"/>
          <geom name="pad_midfoot_3_1"/>
        </body>
        <body name="pad_midfoot_3_2" pos="0.01 0.03 -0.07" childclass="pad">
          <joint name="pad_midfoot_3_2"/>
          <geom name="pad_midfoot_3_2"/>
        </body>
        <body name="pad_midfoot_4_0" pos="0.03 -0.03 -0.07" childclass="pad">
          <joint name="pad_midfoot_4_0"/>
          <geom name="pad_midfoot_4_0"/>
        </body>
        <body name="pad_midfoot_4_1" pos="0.03 0 -0.07" childclass="pad">
          <joint name="pad_midfoot_4_1"/>
          <geom name="pad_midfoot_4_1"/>
        </body>
        <body name="pad_midfoot_4_2" pos="0.03 0.03 -0.07" childclass="pad">
          <joint name="pad_midfoot_4_2"/>
          <geom name="pad_midfoot_4_2"/>
        </body>
        <body name="pad_midfoot_5_0" pos="0.05 -0.03 -0.07" childclass="pad">
          <joint name="pad_midfoot_5_0"/>
          <geom name="pad_midfoot_5_0"/>
        </body>
        <body name="pad_midfoot_5_1" pos="0.05 0 -0.07" childclass="pad">
          <joint name="pad_midfoot_5_1"/>
          <geom name="pad_midfoot_5_1"/>
        </body>
        <body name="pad_midfoot_5_2" pos="0.05 0.03 -0.07" childclass="pad">
          <joint name="pad_midfoot_5_2"/>
          <geom name="pad_midfoot_5_2"/>
        </body>
        <body name="pad_midfoot_6_0" pos="0.07 -0.03 -0.07" childclass="pad">
          <joint name="pad_midfoot_6_0"/>
          <geom name="pad_midfoot_6_0"/>
        </body>
        <body name="pad_midfoot_6_1" pos="0.07 0 -0.07" childclass="pad">
          <joint name="pad_midfoot_6_1"/>
          <geom name="pad_midfoot_6_1"/>
        </body>
        <body name="pad_midfoot_6_2" pos="0.07 0.03 -0.07" childclass="pad">
          <joint name="pad_midfoot_6_2"/>
          <geom name="pad_midfoot_6_2"/>
        </body>
        <body name="pad_meta_7_0" pos="0.09 -0.03 -0.07" childclass="pad">
          <joint name="pad_meta_7_0"/>
          <geom name="pad_meta_7_0"/>
        </body>
        <body name="pad_meta_7_1" pos="0.09 0 -0.07" childclass="pad">
          <joint name="pad_meta_7_1"/>
          <geom name="pad_meta_7_1"/>
        </body>
        <body name="pad_meta_7_2" pos="0.09 0.03 -0.07" childclass="pad">
          <joint name="pad_meta_7_2"/>
          <geom name="pad_meta_7_2"/>
        </body>
        <body name="pad_meta_8_0" pos="0.11 -0.03 -0.07" childclass="pad">
          <joint name="pad_meta_8_0"/>
          <geom name="pad_meta_8_0"/>
        </body>
        <body name="pad_meta_8_1" pos="0.11 0 -0.07" childclass="pad">
          <joint name="pad_meta_8_1"/>
          <geom name="pad_meta_8_1"/>
        </body>
        <body name="pad_meta_8_2" pos="0.11 0.03 -0.07" childclass="pad">
          <joint name="pad_meta_8_2"/>
          <geom name="pad_meta_8_2"/>
        </body>
        <body name="pad_meta_9_0" pos="0.13 -0.03 -0.07" childclass="pad">
          <joint name="pad_meta_9_0"/>
          <geom name="pad_meta_9_0"/>
        </body>
        <body name="pad_meta_9_1" pos="0.13 0 -0.07" childclass="pad">
          <joint name="pad_meta_9_1"/>
          <geom name="pad_meta_9_1"/>
        </body>
        <body name="pad_meta_9_2" pos="0.13 0.03 -0.07" childclass="pad">
          <joint name="pad_meta_9_2"/>
          <geom name="pad_meta_9_2"/>
        </body>
            <body name="toes" pos="0.14 0 0">
              <joint name="mtpj" type="hinge" axis="0 -1 0" range="-0.5 1.0" damping="0.05" solreflimit="0.001 1"/>
              <inertial pos="0.03 0 -0.055" mass="0.1" diaginertia="0.00005 0.00005 0.00008"/>
              <geom name="toe_body" type="box" size="0.03 0.045 0.012" pos="0.03 0 -0.055"/>
              <geom name="mtpj_joint_pulley" type="cylinder" size="0.02 0.01" pos="0 0 -0.05" euler="1.5708 0 0" mass="0.02"/>
        <body name="pad_toe_0_0" pos="0.015 -0.03 -0.07" childclass="pad">
          <joint name="pad_toe_0_0"/>
          <geom name="pad_toe_0_0"/>
        </body>
        <body name="pad_toe_0_1" pos="0.015 0 -0.07" childclass="pad">
          <joint name="pad_toe_0_1"/>
          <geom name="pad_toe_0_1"/>
        </body>
        <body name="pad_toe_0_2" pos="0.015 0.03 -0.07" childclass="pad">
          <joint name="pad_toe_0_2"/>
          <geom name="pad_toe_0_2"/>
        </body>
        <body name="pad_toe_1_0" pos="0.04 -0.03 -0.07" childclass="pad">
          <joint name="pad_toe_1_0"/>
          <geom name="pad_toe_1_0"/>
        </body>
        <body name="pad_toe_1_1" pos="0.04 0 -0.07" childclass="pad">
          <joint name="pad_toe_1_1"/>
          <geom name="pad_toe_1_1"/>
        </body>
        <body name="pad_toe_1_2" pos="0.04 0.03 -0.07" childclass="pad">
          <joint name="pad_toe_1_2"/>
          <geom name="pad_toe_1_2"/>
        </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <!-- cable stretch beyond the slack, per cable; L = r_d q_drive - r_j q_joint (positive drive
         rotation pulls TA/TEX and dorsiflexes). springlength = [never, slack/2]: pull-only spring.
         Radii, stiffness and slack are set by the rig (README.md). -->
    <fixed name="ta" stiffness="1e5" springlength="-10 0.0005">
      <joint joint="ankle_drive" coef="0.03"/>
      <joint joint="ankle" coef="-0.06"/>
    </fixed>
    <fixed name="at" stiffness="1e5" springlength="-10 0.0005">
      <joint joint="ankle_drive" coef="-0.03"/>
      <joint joint="ankle" coef="0.06"/>
    </fixed>
    <fixed name="tex" stiffness="1e5" springlength="-10 0.0005">
      <joint joint="mtpj_drive" coef="0.02"/>
      <joint joint="mtpj" coef="-0.02"/>
    </fixed>
    <fixed name="tfl" stiffness="1e5" springlength="-10 0.0005">
      <joint joint="mtpj_drive" coef="-0.02"/>
      <joint joint="mtpj" coef="0.02"/>
    </fixed>
  </tendon>

  <actuator>
    <!-- shank mechanism: position servos (gains set by the rig); shank_z is the series-elastic load axis -->
    <general name="shank_x" joint="shank_x" biastype="affine" gainprm="2e4" biasprm="0 -2e4 -800" forcerange="-3000 3000"/>
    <general name="shank_z" joint="shank_z" biastype="affine" gainprm="2e4" biasprm="0 -2e4 -400" forcerange="-5000 5000"/>
    <general name="shank_pitch" joint="shank_pitch" biastype="affine" gainprm="3000" biasprm="0 -3000 -60" forcerange="-500 500"/>
    <!-- drive pulleys: AC servo + gearbox in position mode (motor drive's own loop); ctrl = pulley angle -->
    <general name="ankle_drive" joint="ankle_drive" biastype="affine" gainprm="300" biasprm="0 -300 -6" forcerange="-75 75"/>
    <general name="mtpj_drive" joint="mtpj_drive" biastype="affine" gainprm="150" biasprm="0 -150 -3" forcerange="-38 38"/>
  </actuator>

</mujoco>
