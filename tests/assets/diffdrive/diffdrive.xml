<!--
  Test robot for "bring your own robot" (tests/test_robot_spec.py): a small two-wheel
  differential drive with a passive ball caster, unlike the ATCR in every respect (2 driven
  wheels instead of 4, cylinder tyres, 15 kg instead of 52, r 0.05 m, track 0.30 m, MuJoCo
  velocity servos instead of the harness's PI drive, MuJoCo's default contact bitmasks and
  friction cone). All dimensions are assumptions (a small indoor delivery base).

  No floor: the harness adds it (and the sensors it reads) around this model.
  Frame: base origin on the wheel axle, +x forward, +y left, +z up.
-->
<mujoco model="diffdrive">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast"/>

  <worldbody>
    <!-- z = wheel radius 0.05 minus ~0.2 mm static contact penetration -->
    <body name="chassis" pos="0 0 0.0498">
      <freejoint name="root"/>
      <!-- 15 kg base, CoM 8 cm behind the axle (the caster carries ~47 %), 3 cm above it;
           inertia of a 0.40 x 0.22 x 0.12 m box -->
      <inertial pos="-0.08 0 0.03" mass="15" diaginertia="0.079 0.218 0.261"/>
      <geom name="deck" type="box" size="0.2 0.11 0.06" pos="-0.05 0 0.04" mass="0"
            rgba="0.2 0.45 0.8 1"/>

      <body name="left_wheel" pos="0 0.15 0">
        <joint name="left_axle" type="hinge" axis="0 1 0" damping="0.005"/>
        <geom name="left_tyre" type="cylinder" size="0.05 0.015" euler="1.5708 0 0" mass="0.8"
              rgba="0.1 0.1 0.1 1"/>
      </body>
      <body name="right_wheel" pos="0 -0.15 0">
        <joint name="right_axle" type="hinge" axis="0 1 0" damping="0.005"/>
        <geom name="right_tyre" type="cylinder" size="0.05 0.015" euler="1.5708 0 0"
              mass="0.8" rgba="0.1 0.1 0.1 1"/>
      </body>
      <!-- passive ball caster: a free-rolling sphere (ball joint) 17 cm behind the axle -->
      <body name="caster" pos="-0.17 0 -0.025">
        <joint name="caster_ball" type="ball" damping="0.0005"/>
        <geom name="caster_ball" type="sphere" size="0.0248" mass="0.2" rgba="0.7 0.7 0.7 1"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- velocity servos: torque = kv (ctrl - qdot), ctrl = wheel speed [rad/s] -->
    <velocity name="left_motor" joint="left_axle" kv="3" forcerange="-4 4" ctrlrange="-25 25"/>
    <velocity name="right_motor" joint="right_axle" kv="3" forcerange="-4 4"
              ctrlrange="-25 25"/>
  </actuator>
</mujoco>
