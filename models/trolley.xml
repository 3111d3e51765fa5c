<!--
  Airport luggage trolley, towed by the ATCR front-first (+x of the trolley frame points to
  the robot). Body origin = frame centre at caster-axle height (z = caster radius above the
  floor at rest).

  Dimensions/mass are assumptions from typical airport trolleys (e.g. ~1.0 m x 0.55 m
  frames, 150-200 mm wheels, 15-30 kg empty); the group has not measured one.
  Wheels: two rigid rear wheels + two swivel front casters (swivel hinge with damping,
  wheel trailing 4 cm behind the swivel axis so it self-aligns). 12 DoF per trolley.

  Collision bitmasks (shared with atcr.xml): floor 1/0, wheels 2/1, frames 4/5.
  Caster priority 0 < floor tiles (1), like the robot's tyres: the tile's friction and condim
  govern (a wet patch is wet for trolleys too). atcr_mj.world.trolleys.TrolleyConfig sets
  priority 2 (above the floor) when trolley.caster_friction > 0 asks for the caster's own mu.

  Rolling resistance is Coulomb (speed-independent): each caster axle gets
  frictionloss = Crr * N_i * r_c, with N_i the static normal load of that caster (computed
  from the compiled trolley at rest, payload included) and r_c = 0.075 m; no viscous axle
  damping. Crr 0.02 (TrolleyConfig default): castor rolling resistance is 1-3 % of the load
  on hard floors for rubber/polyurethane treads (castor makers' ISO 2175 / EN 12527 data);
  the values written below are placeholders that TrolleyConfig overrides.

  Couplings (atcr_mj.world.trolleys): "drawbar" = an A-frame of two spring tendons from the
  previous tow point (robot hitch or tow_rear) to bar_l / bar_r, rigid with this trolley in
  yaw and pivoting at the pin; "rope" = one slack tendon to tow_front.
-->
<mujoco model="trolley">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10"/>

  <default>
    <default class="caster">
      <!-- caster wheel radius 0.075 m (150 mm wheel): assumption. Sphere contact (1 contact,
           cheap). priority 0: the floor tile's friction governs; friction 0.5 is only used
           when TrolleyConfig.caster_friction > 0 replaces it (with priority 2). -->
      <geom type="sphere" size="0.075" contype="2" conaffinity="1" condim="3" priority="0"
            friction="0.5 0.005 0.0001" mass="0.5" group="3" rgba="0.3 0.3 0.3 0.5"/>
      <!-- rolling resistance: Coulomb frictionloss on the axle, no viscous damping. Placeholder
           for an empty 20 kg trolley, Crr 0.02, equal loads: 0.02*20*9.81/4*0.075 = 0.074 N*m;
           TrolleyConfig sets the per-caster value from its static load. -->
      <joint type="hinge" axis="0 1 0" damping="0" frictionloss="0.074" armature="0.0005"/>
    </default>
    <default class="caster_visual">
      <geom type="cylinder" size="0.075 0.02" euler="1.5708 0 0" contype="0" conaffinity="0"
            group="1" mass="0" rgba="0.1 0.1 0.1 1"/>
    </default>
    <default class="swivel">
      <!-- swivel hinge: damping 0.05 N*m*s/rad damps caster shimmy (assumption) -->
      <joint type="hinge" axis="0 0 1" damping="0.05" armature="0.001"/>
      <geom type="capsule" size="0.012" fromto="0 0 0.075 -0.04 0 0" contype="0"
            conaffinity="0" group="1" mass="0.2" rgba="0.6 0.6 0.6 1"/>
    </default>
    <default class="tube">
      <geom type="capsule" size="0.015" contype="0" conaffinity="0" group="1" mass="0"
            rgba="0.75 0.75 0.8 1"/>
    </default>
  </default>

  <worldbody>
    <!-- z = 0.0747: caster radius 0.075 minus ~0.3 mm static penetration -->
    <body name="frame" pos="0 0 0.0747">
      <freejoint name="free"/>
      <!-- frame mass 17.6 kg so that frame + 4 x 0.5 kg wheels + 2 x 0.2 kg forks = 20 kg
           (empty trolley mass: assumption). CoM 0.25 m above axle (basket + handle).
           Inertia of a 1.0 x 0.55 x 0.5 m box of 17.6 kg: assumption. -->
      <inertial pos="0 0 0.25" mass="17.6" diaginertia="0.81 1.83 1.91"/>
      <!-- deck: 1.0 m long x 0.55 m wide (assumption), 0.12 .. 0.16 m above the floor -->
      <geom name="deck" type="box" size="0.5 0.275 0.02" pos="0 0 0.065" contype="4"
            conaffinity="5" condim="3" friction="0.6 0.005 0.0001" mass="0"
            rgba="0.55 0.55 0.6 1"/>
      <!-- visual handle at the rear (0.95 m high) and luggage rest at the front -->
      <geom class="tube" fromto="-0.48 0.25 0.09 -0.55 0.25 0.88"/>
      <geom class="tube" fromto="-0.48 -0.25 0.09 -0.55 -0.25 0.88"/>
      <geom class="tube" fromto="-0.55 0.27 0.88 -0.55 -0.27 0.88"/>
      <geom class="tube" fromto="0.46 0.25 0.09 0.42 0.25 0.55"/>
      <geom class="tube" fromto="0.46 -0.25 0.09 0.42 -0.25 0.55"/>
      <geom class="tube" fromto="0.42 0.26 0.55 0.42 -0.26 0.55"/>
      <!-- tow points: 1 cm outside the deck ends, 0.2 m above the floor (level with the
           robot hitch). tow_front = rope eye; tow_rear = drawbar pin / rope eye of the next
           trolley; bar_l / bar_r = drawbar (A-frame) anchors, 0.4 m apart (assumption). -->
      <site name="tow_front" pos="0.51 0 0.1253" size="0.015" rgba="0 0.8 0 1"/>
      <site name="tow_rear" pos="-0.51 0 0.1253" size="0.015" rgba="0.8 0 0 1"/>
      <site name="bar_l" pos="0.51 0.2 0.1253" size="0.01" rgba="0 0.8 0 1"/>
      <site name="bar_r" pos="0.51 -0.2 0.1253" size="0.01" rgba="0 0.8 0 1"/>

      <!-- rear rigid wheels at x = -0.42, y = +-0.22 (assumption) -->
      <body name="caster_rl" pos="-0.42 0.22 0">
        <joint name="caster_rl" class="caster"/>
        <geom name="caster_rl_geom" class="caster"/>
        <geom class="caster_visual"/>
      </body>
      <body name="caster_rr" pos="-0.42 -0.22 0">
        <joint name="caster_rr" class="caster"/>
        <geom name="caster_rr_geom" class="caster"/>
        <geom class="caster_visual"/>
      </body>
      <!-- front swivel casters at x = +0.42, y = +-0.22; 4 cm trail (assumption) -->
      <body name="swivel_fl" pos="0.42 0.22 0">
        <joint name="swivel_fl" class="swivel"/>
        <geom class="swivel"/>
        <body name="caster_fl" pos="-0.04 0 0">
          <joint name="caster_fl" class="caster"/>
          <geom name="caster_fl_geom" class="caster"/>
          <geom class="caster_visual"/>
        </body>
      </body>
      <body name="swivel_fr" pos="0.42 -0.22 0">
        <joint name="swivel_fr" class="swivel"/>
        <geom class="swivel"/>
        <body name="caster_fr" pos="-0.04 0 0">
          <joint name="caster_fr" class="caster"/>
          <geom name="caster_fr_geom" class="caster"/>
          <geom class="caster_visual"/>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <!-- MuJoCo excludes only parent-child pairs; the front caster wheels are grandchildren
         of the frame. The bitmasks already keep wheels off frames; these excludes make it
         independent of the bitmasks. -->
    <exclude body1="frame" body2="caster_fl"/>
    <exclude body1="frame" body2="caster_fr"/>
    <exclude body1="frame" body2="caster_rl"/>
    <exclude body1="frame" body2="caster_rr"/>
  </contact>
</mujoco>
