<!--
  ATCR: 4-wheel skid-steer autonomous trolley collection robot.

  Frame convention: base body origin = centre of the footprint at wheel-axle height
  (z = wheel radius above the floor at rest); +x forward, +y left, +z up.
  Footprint ~0.45 m x 0.45 m, height ~1.2 m (group's robot dimensions). Everything not
  stated by the group is marked "assumption".

  This file has no floor: it is loaded by atcr_mj.world.scene.build_scene, which adds the
  floor, the trolleys and the tow ropes. Collision bitmasks used by the whole scene:
    bit 0 (1) floor geoms          contype=1 conaffinity=0
    bit 1 (2) wheels / casters     contype=2 conaffinity=1   (touch the floor only)
    bit 2 (4) chassis / frames     contype=4 conaffinity=5   (floor + other bodies)
-->
<mujoco model="atcr">
  <!-- Options (measured): dt <= 2 ms for skid-steer turning, implicitfast integrates the
       velocity servos implicitly, elliptic cones cut yaw jitter. -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10"/>

  <default>
    <!-- Contact softness: MuJoCo's default solref "0.02 1" / solimp (a numerical choice, not a
         tyre model). robot.tyre_stiffness > 0 replaces it by a tyre model (direct solref from
         the tyre's radial stiffness and damping, see robot.py); off by default because it
         measured worse (robot.py docstring). -->
    <default class="wheel">
      <!-- Sphere collision wheels: 1 contact per wheel at the tyre centreline (well-defined
           track width) and ~35% cheaper per step than cylinders (2 rim-edge contacts;
           measured). The visual cylinder is in class "wheel_visual".
           condim 3: sliding friction only (condim 6 adds torsional friction that further
           resists skid turning). Priority 0: floor tiles (priority 1) govern the tyre-floor
           friction; friction here applies only against non-floor geoms. -->
      <geom type="sphere" size="0.08" contype="2" conaffinity="1" condim="3" friction="1.0 0.005 0.0001"
            priority="0" group="3" rgba="0.3 0.3 0.3 0.5"/>
      <!-- wheel hinge: bearing damping 0.01 N m s/rad (assumption). armature = reflected
           motor + gearbox inertia, DERIVED in robot.py as N^2 (J_m + J_g) from robot.gear_ratio
           (16), robot.rotor_inertia (0.347e-4 kg m^2, Yaskawa SGMP-03 300 W flat servo motor)
           and robot.gearbox_inertia (0.05e-4 kg m^2 at the motor shaft, assumption):
           256 x 0.397e-4 = 0.01016 kg m^2. The value here is overwritten. -->
      <joint type="hinge" axis="0 1 0" damping="0.01" armature="0.01016"/>
    </default>
    <default class="wheel_visual">
      <geom type="cylinder" size="0.08 0.025" contype="0" conaffinity="0" group="1" mass="0"
            euler="1.5708 0 0" rgba="0.15 0.15 0.15 1"/>
    </default>
    <default class="body_col">
      <geom contype="4" conaffinity="5" condim="3" friction="0.6 0.005 0.0001"/>
    </default>
    <default class="wheel_motor">
      <!-- Wheel drive: PI speed loop (I-P form) with torque limit, run by MuJoCo at the physics
           rate. ctrl = wheel speed command [rad/s]; the activation integrates it (dyntype
           integrator, act = reference angle q*), and
             tau = Ki (q* - q) - Kp qdot,   clamped to +-wheel_torque_limit,
           i.e. the integral of the speed error times Ki, plus Kp times the (measured) speed:
           zero steady-state speed error under any constant load. Ki = robot.speed_ki
           421.6 N m/rad, Kp = robot.speed_kp 13.42 N m s/rad (20 Hz crossover on J_eff
           0.107 kg m^2: closed loop wn = 63 rad/s, zeta = 1.0). Kp is integrated implicitly by
           implicitfast; actearly applies the updated act in the same step. forcerange
           +-13.75 N m = 16 x 0.955 N m x 0.9, ctrlrange +-19.635 rad/s = 3000 rpm / 16; robot.py
           overwrites gains and limits from the config. -->
      <general dyntype="integrator" gaintype="fixed" biastype="affine" gainprm="421.6"
               biasprm="0 -421.6 -13.42" actearly="true" forcelimited="true"
               forcerange="-13.75 13.75" ctrllimited="true" ctrlrange="-19.635 19.635"/>
    </default>
  </default>

  <worldbody>
    <!-- z = 0.07975: wheel radius 0.08 minus ~0.25 mm static contact penetration, so the robot
         starts at rest on the floor. -->
    <body name="base" pos="0 0 0.07975">
      <freejoint name="base_free"/>
      <!-- Base (chassis + battery + mast) mass 52 kg: assumption (group: ~50-60 kg incl.
           battery; 4 x 1.5 kg wheels come on top -> 58 kg total). CoM 0.15 m above the axle
           (heavy battery low, light 1.2 m mast). Inertia: box 0.45 x 0.33 x 0.6 m of 52 kg,
           I = m/12 (a^2 + b^2): assumption. -->
      <inertial pos="0 0 0.15" mass="52" diaginertia="2.03 2.44 1.35"/>
      <site name="base_site" pos="0 0 0" size="0.02" rgba="1 0 0 1"/>
      <!-- chassis: 0.45 long x 0.31 wide (wheels sit outside), 0.04 .. 0.30 m above floor -->
      <geom name="chassis" class="body_col" type="box" size="0.225 0.155 0.13" pos="0 0 0.09"
            mass="0" rgba="0.95 0.6 0.1 1"/>
      <!-- mast up to 1.2 m above the floor (group dimension); collision box -->
      <geom name="mast" class="body_col" type="box" size="0.12 0.12 0.45" pos="0 0 0.67"
            mass="0" rgba="0.85 0.85 0.85 1"/>
      <geom name="lidar" type="cylinder" size="0.05 0.02" pos="0.08 0 1.12" contype="0"
            conaffinity="0" group="1" mass="0" rgba="0.1 0.1 0.1 1"/>
      <!-- Rear hitch: 1 cm behind the chassis, 0.2 m above the floor (same height as the
           trolley tow sites, so the rope is level): assumption. -->
      <site name="hitch" pos="-0.235 0 0.12025" size="0.015" rgba="0 0.8 0 1"/>

      <!-- Wheelbase 0.30 m (x = +-0.15), track 0.38 m (y = +-0.19): assumption, chosen so
           the footprint incl. 0.05 m wide tyres is 0.45 x 0.43 m. Wheel radius 0.08 m:
           assumption (group brief ~0.08 m). Wheel mass 1.5 kg: assumption. -->
      <body name="wheel_fl" pos="0.15 0.19 0">
        <joint name="wheel_fl" class="wheel"/>
        <geom name="wheel_fl_geom" class="wheel" mass="1.5"/>
        <geom name="wheel_fl_vis" class="wheel_visual"/>
      </body>
      <body name="wheel_fr" pos="0.15 -0.19 0">
        <joint name="wheel_fr" class="wheel"/>
        <geom name="wheel_fr_geom" class="wheel" mass="1.5"/>
        <geom name="wheel_fr_vis" class="wheel_visual"/>
      </body>
      <body name="wheel_rl" pos="-0.15 0.19 0">
        <joint name="wheel_rl" class="wheel"/>
        <geom name="wheel_rl_geom" class="wheel" mass="1.5"/>
        <geom name="wheel_rl_vis" class="wheel_visual"/>
      </body>
      <body name="wheel_rr" pos="-0.15 -0.19 0">
        <joint name="wheel_rr" class="wheel"/>
        <geom name="wheel_rr_geom" class="wheel" mass="1.5"/>
        <geom name="wheel_rr_vis" class="wheel_visual"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="act_fl" class="wheel_motor" joint="wheel_fl"/>
    <general name="act_fr" class="wheel_motor" joint="wheel_fr"/>
    <general name="act_rl" class="wheel_motor" joint="wheel_rl"/>
    <general name="act_rr" class="wheel_motor" joint="wheel_rr"/>
  </actuator>

  <sensor>
    <framepos name="base_pos" objtype="site" objname="base_site"/>
    <framequat name="base_quat" objtype="site" objname="base_site"/>
    <!-- world-frame linear velocity (no reftype -> world) -->
    <framelinvel name="base_linvel" objtype="site" objname="base_site"/>
    <!-- body-frame angular velocity -->
    <gyro name="base_gyro" site="base_site"/>
    <jointvel name="wheel_fl_vel" joint="wheel_fl"/>
    <jointvel name="wheel_fr_vel" joint="wheel_fr"/>
    <jointvel name="wheel_rl_vel" joint="wheel_rl"/>
    <jointvel name="wheel_rr_vel" joint="wheel_rr"/>
    <actuatorfrc name="act_fl_frc" actuator="act_fl"/>
    <actuatorfrc name="act_fr_frc" actuator="act_fr"/>
    <actuatorfrc name="act_rl_frc" actuator="act_rl"/>
    <actuatorfrc name="act_rr_frc" actuator="act_rr"/>
  </sensor>
</mujoco>
