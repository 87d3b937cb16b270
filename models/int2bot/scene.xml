<!-- Int2Bot on the lab floor. The foot is fixed, so the floor is only for the picture. -->
<mujoco model="int2bot scene">
  <include file="int2bot.xml"/>

  <!-- Physics step 0.5 ms: the controller runs at 1 kHz (estimate for the NI cRIO-9082 loop),
       two physics steps per control period. -->
  <option timestep="0.0005" integrator="implicitfast"/>

  <statistic center="0 0 0.6" extent="1.4"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
  </visual>

  <asset>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
      markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5" reflectance="0.2"/>
  </asset>

  <worldbody>
    <light pos="0 -1 2.5" dir="0 0.3 -1" directional="true"/>
    <geom name="floor" size="0 0 0.05" type="plane" material="groundplane" rgba="0.3 0.35 0.4 1" contype="0" conaffinity="0"/>
  </worldbody>
</mujoco>
