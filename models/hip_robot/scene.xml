<!-- The hip robot over the instrumented treadmill (models/common/treadmill.xml). -->
<mujoco model="hip_robot scene">
  <include file="hip_robot.xml"/>
  <include file="../common/treadmill.xml"/>

  <!-- 0.1 ms physics step, one per control period: Table VI's lambda = 9010 1/s needs a
       zero-order-hold period below 2/lambda = 0.22 ms (model card). -->
  <option timestep="0.0001" integrator="implicitfast"/>

  <statistic center="0 0 0.6" extent="1.6"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
  </visual>

  <worldbody>
    <light pos="0 -1.5 2.5" dir="0 0.4 -1" directional="true"/>
    <!-- lab floor under the treadmill, for the picture only -->
    <geom name="floor" size="0 0 0.05" type="plane" pos="0 0 -0.08" rgba="0.3 0.35 0.4 1" contype="0" conaffinity="0"/>
  </worldbody>
</mujoco>
