<!-- The running foot on the instrumented treadmill (models/common/treadmill.xml). -->
<mujoco model="running_foot scene">
  <include file="running_foot.xml"/>
  <include file="../common/treadmill.xml"/>

  <!-- 0.5 ms physics step, controller at 1 kHz (estimate; the seed does not give its loop rate). -->
  <option timestep="0.0005" integrator="implicitfast"/>

  <statistic center="0 0 0.3" extent="1.2"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
  </visual>

  <worldbody>
    <light pos="0 -1 2.5" dir="0 0.3 -1" directional="true"/>
    <!-- lab floor under the treadmill, for the picture only -->
    <geom name="floor" size="0 0 0.05" type="plane" pos="0 0 -0.08" rgba="0.3 0.35 0.4 1" contype="0" conaffinity="0"/>
  </worldbody>
</mujoco>
