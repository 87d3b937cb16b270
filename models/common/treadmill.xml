<!-- Instrumented single-belt treadmill, leg_testbench default (see README.md in this folder).

     Use from a rig's scene.xml:   <include file="../common/treadmill.xml"/>
     For a split belt or other dimensions build it in code instead:
         leg_testbench.treadmill.add_treadmill(spec, split=True, length=..., width=...)
     This file is exactly what add_treadmill(spec) builds with its defaults (a test checks it).

     Walking surface: the top face of geom "belt", world z = 0, x in [-0.8, 0.8], y in [-0.3, 0.3].
     The belt box is 2.1 m long = 1.6 m walking length + 0.5 m wrap length; the device
     leg_testbench.treadmill.Treadmill keeps the slide "belt" in [-0.25, 0.25] by shifting it by
     exactly belt_wrap = 0.5 m. Nothing else may be at z in [-0.02, 0] under the walking area.
     No compiler/option/default elements here, so including it changes nothing else in a scene. -->
<mujoco model="treadmill">
  <worldbody>
    <!-- force plate, fixed to the world; its site is the plate origin O on the walking surface -->
    <body name="belt_plate" pos="0 0 0">
      <geom name="belt_plate" type="box" size="1.05 0.3 0.025" pos="0 0 -0.045"
            contype="0" conaffinity="0" mass="20" rgba="0.55 0.57 0.6 1"/>
      <site name="belt_plate" pos="0 0 0" size="0.01"/>
      <!-- the belt: top face at z = 0, moves along x; armature = reflected inertia of rollers,
           motor and belt loop [kg] -->
      <body name="belt">
        <joint name="belt" type="slide" axis="1 0 0" armature="60" limited="false"/>
        <geom name="belt" type="box" size="1.05 0.3 0.01" pos="0 0 -0.01" mass="5"
              friction="1 0.005 0.0001" rgba="0.15 0.15 0.17 1"/>
      </body>
    </body>
  </worldbody>

  <contact>
    <!-- a scene floor may overlap the belt box without touching it -->
    <exclude body1="world" body2="belt"/>
  </contact>

  <actuator>
    <!-- belt motor + speed controller: force = kv (ctrl - slide velocity); ctrl = -belt speed -->
    <velocity name="belt" joint="belt" kv="10000" ctrllimited="false" forcelimited="false"/>
  </actuator>

  <sensor>
    <!-- wrench of the world on the plate assembly at site belt_plate, site (= world) axes -->
    <force name="belt_force" site="belt_plate"/>
    <torque name="belt_torque" site="belt_plate"/>
  </sensor>

  <custom>
    <numeric name="belt_wrap" size="1" data="0.5"/>
  </custom>
</mujoco>
