<!-- COMAN on the instrumented treadmill (models/common/treadmill.xml: belt top at z = 0). The rig
     (experiments/rigs/coman.py) sets the mode (planar root joints or floating base), the SEA and
     servo figures and removes the accessories before compiling. -->
<mujoco model="coman scene">
  <include file="coman.xml"/>
  <include file="../common/treadmill.xml"/>

  <!-- 0.5 ms physics step: two steps per 1 ms control period (seed §III-B); the SEA PI loop runs at
       every physics step (2 kHz, estimate). -->
  <option timestep="0.0005" integrator="implicitfast"/>

  <statistic center="0 0 0.5" extent="1.6"/>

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
    <!-- floor below the treadmill, for the picture only -->
    <geom name="floor" size="0 0 0.05" type="plane" pos="0 0 -0.07" material="groundplane" contype="0" conaffinity="0"/>
  </worldbody>
</mujoco>
