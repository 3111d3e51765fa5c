<!--
  Docking arm of the ATCR: a cylindrical lift + yaw + telescope that carries the hitch pin
  to a parked trolley's tow point (issue 14). Standalone MJCF: no floor, no robot; the root
  body "mount" is fixed to the world here and welded to the robot's base body at its hitch
  site by atcr_mj.world.docking_arm.attach_arm.

  Names. The elements are named without a prefix here; the code always attaches the file
  with the prefix "arm_" (MuJoCo warns into MUJOCO_LOG.TXT on an empty prefix), so every
  compiled model has arm_mount, arm_lift / arm_yaw / arm_reach (bodies, joints, actuators),
  arm_hitch (site) and arm_vmax (numeric). Below, the prefixed names are used.

  Why this design. Each joint maps to one docking error axis:
    arm_reach (telescope, slide)  the longitudinal gap to the tow point,
    arm_yaw   (hinge about z)     the lateral offset, y = r sin(psi),
    arm_lift  (slide along z)     the tow point's height.
  There is no elbow, so no singularity inside the workspace: a planar 2R arm is singular at
  full reach and folds its elbow through the trolley when the target comes close; the
  cylindrical arm's position Jacobian has rank 3 for every r >= 0.12 m. Prismatic stages
  are what AGV tow hitches use. The hitch's yaw is NOT a free coordinate: it equals psi,
  which the lateral offset fixes, so a trolley parked at a yaw other than the bearing of its
  tow point is latched with that yaw error (a pin latch tolerates it; the base's heading
  is what aligns it).

  Frames. arm_mount: origin at the robot's hitch site, +x = robot forward, +z up; the arm
  points BACKWARD (-x). The yaw axis is 0.04 m behind the mount (the lift carriage sits
  between the mount rail and the turntable); a fixed boom segment of 0.12 m reaches beyond
  the yaw axis, so the hitch tip is at x = -(0.12 + reach) in the yaw frame. Site arm_hitch
  (the hitch pin) is at the tip, its x axis pointing OUT of the arm (backward along the
  boom), z up. At lift 0 the pin is at the mount's height (0.2 m above the floor on the
  ATCR, level with the trolleys' tow points).

  Joint ranges (assumptions): lift +-0.04 m (tow point height spread of airport trolleys),
  yaw +-0.6 rad, reach 0 .. 0.50 m.

  Masses (assumption): lift stage 1.5 kg, yaw stage 1.0 kg (turntable + fixed boom),
  telescope 0.8 kg (tube + jaw). The mount rail is part of the robot's base mass (0 here).

  Actuators (assumption: 24 V linear-actuator / small geared-servo class): one position
  servo per joint, ctrl = joint setpoint, ctrlrange = joint range, force clamped to
  forcerange; kv gives damping ratio ~1 on the moved mass:
    lift   kp 5000 N/m,     kv 257 N*s/m   (2 sqrt(kp * 3.3 kg)), +-400 N, plus a constant
           gravity feed-forward of the 3.3 kg it carries: 3.3 * 9.81 = 32.37 N (biasprm[0]),
           without which the servo sags m g / kp = 6.5 mm. It is inside the force clamp
           (counts against the 400 N) and acts on the lift joint only (a body gravcomp
           would also lift the robot's free joint);
    yaw    kp 300 N*m/rad,  kv 18 N*m*s/rad (zeta 1.03 at full reach, I = 0.253 kg*m^2
           about the yaw axis; overdamped when retracted, I = 0.008), +-60 N*m;
    reach  kp 5000 N/m,     kv 126 N*s/m   (2 sqrt(kp * 0.8 kg)), +-800 N.
  Velocity limits (same class; custom numeric arm_vmax, the ONE place they are written,
  read by atcr_mj.world.docking_arm and used by mink's VelocityLimit): lift 0.05 m/s, yaw
  1.0 rad/s, reach 0.20 m/s. The MJCF servos do not clamp speed: a position servo given a
  step moves as fast as its force clamp allows. The limits hold for the commands the IK
  sends (rate-limited setpoints, atcr_mj.collect.ik), which the servos follow with a lag
  of kv v / kp (2.6 mm lift, 5 mm reach, 0.06 rad yaw at the limit speeds).

  Collision bitmasks (shared with atcr.xml / trolley.xml: floor 1/0, wheels 2/1, frames
  4/5): the arm's geoms are contype 8, conaffinity 4. They touch trolley frames and the
  robot chassis (4/5), not the floor (1/0), not wheels or casters (2/1), not each other
  (8 & 4 = 0). attach_arm excludes arm <-> robot base contacts.
  Collision model: rail (mount), carriage (lift), turntable and fixed boom (yaw), jaw and
  the first 0.10 m of telescope tube behind it (reach). A real 0.12 m boom extending 0.5 m
  is a multi-section telescope; its intermediate sections (between the fixed boom's end
  and the tube's rear end: reach - 0.14 m, up to 0.36 m at full extension) are not geoms:
  one slide joint cannot stretch a geom. The boom runs at the tow height, 4 cm above a
  trolley's deck top, so a deck meets it only when the tow eye is above the lift range.

  No <option> differs from the robot's (timestep 0.002, implicitfast, elliptic, impratio
  10): the values are repeated here so that the arm alone simulates as in the scene.
-->
<mujoco model="docking_arm">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10"/>

  <custom>
    <!-- joint velocity limits, order lift (m/s), yaw (rad/s), reach (m/s): assumption -->
    <numeric name="vmax" data="0.05 1.0 0.20"/>
  </custom>

  <default>
    <default class="arm">
      <geom contype="8" conaffinity="4" condim="3" friction="0.6 0.005 0.0001"
            rgba="0.25 0.45 0.8 1"/>
      <joint armature="0.001" damping="0"/>
    </default>
  </default>

  <worldbody>
    <body name="mount" childclass="arm">
      <!-- lift guide rail against the chassis' rear face; mass in the robot's base -->
      <geom name="rail" type="box" size="0.01 0.03 0.08" pos="0 0 0" mass="0"
            rgba="0.3 0.3 0.35 1"/>
      <body name="lift">
        <joint name="lift" type="slide" axis="0 0 1" range="-0.04 0.04"/>
        <geom name="carriage" type="box" size="0.015 0.04 0.03" pos="-0.025 0 0"
              mass="1.5"/>
        <body name="yaw" pos="-0.04 0 0">
          <joint name="yaw" type="hinge" axis="0 0 1" range="-0.6 0.6"/>
          <geom name="turntable" type="cylinder" size="0.03 0.025" pos="0 0 0"
                mass="0.6"/>
          <!-- fixed boom segment: yaw axis to x = -0.12 -->
          <geom name="boom" type="box" size="0.06 0.025 0.02" pos="-0.06 0 0" mass="0.4"/>
          <body name="reach" pos="-0.12 0 0">
            <joint name="reach" type="slide" axis="-1 0 0" range="0 0.50"/>
            <!-- tip jaw: 4 cm long, ends at the pin (never past it); 4.6 cm tall, so it
                 clears a trolley deck 4 cm below the tow eye by > 1.5 cm -->
            <geom name="jaw" type="box" size="0.02 0.03 0.023" pos="0.02 0 0" mass="0.3"
                  rgba="0.9 0.75 0.1 1"/>
            <geom name="tube" type="box" size="0.05 0.018 0.015" pos="0.09 0 0"
                  mass="0.5"/>
            <!-- hitch pin: x out of the arm (backward), z up -->
            <site name="hitch" pos="0 0 0" quat="0 0 0 1" size="0.012"
                  rgba="0 0.8 0 1"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- lift: <position kp=5000 kv=257> plus the gravity feed-forward biasprm[0] = 32.37 N
         (header); written as <general> because <position> has no bias offset -->
    <general name="lift" joint="lift" gaintype="fixed" biastype="affine"
             gainprm="5000" biasprm="32.37 -5000 -257" ctrlrange="-0.04 0.04"
             forcerange="-400 400"/>
    <position name="yaw" joint="yaw" kp="300" kv="18" ctrlrange="-0.6 0.6"
              forcerange="-60 60"/>
    <position name="reach" joint="reach" kp="5000" kv="126" ctrlrange="0 0.50"
              forcerange="-800 800"/>
  </actuator>
</mujoco>
