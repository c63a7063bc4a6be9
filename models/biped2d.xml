<!--
  armswing-mj: planar 9-link biped of Kaddar, Aoustin, Chevallereau (2015), Table 1.

  Frame: x forward, z up; every joint is a hinge about +y, so a positive angle
  turns a link's "down" direction backwards (hip > 0: leg behind the torso,
  knee > 0: knee flexed with the shank behind the thigh, ankle > 0: toe down,
  root_pitch > 0: torso leaning forward). All angles zero = standing straight,
  feet flat on the floor, arms hanging along the torso.

  The torso frame sits at the hip; root_x and root_z are world slides, so the
  base translation is exactly (qpos[root_x], qpos[root_z]) + the standing hip
  height below.

  Masses, CoM offsets and inertias (about y, at the CoM) are those of SPEC
  section 1; they are given as explicit <inertial> elements and every visual
  geom has contype = conaffinity = 0, so geometry never changes the dynamics
  and nothing but the heel and toe spheres touches anything. Legs and arms are
  offset in y (+-0.09 m legs, +-0.2 m arms) so that a side view shows both;
  the offset has no effect on the planar dynamics (hinges about y, no
  collisions between limbs).

  Contact and solver settings, chosen for a stiff, non-slipping heel/toe
  contact, checked by the forward replay of the optimal gaits (replay.py):
  - timestep 0.5 ms with the implicitfast integrator (the PD damping of the
    light feet is integrated implicitly).
  - solref "0.001 6": a 1 ms contact time constant (MuJoCo asks >= 2 timesteps)
    keeps the stance foot's sinking below 0.4 mm; with 4 ms the feedforward
    torques of an optimal gait let the stance ankle drift 0.02 rad a step. The
    damping ratio 6 absorbs the toe impact in about 30 ms instead of bouncing
    the new stance foot for 100 ms (the gait's rigid impact is plastic).
  - solimp "0.9 0.99 0.001": impedance 0.9 at first touch, rising to 0.99 at
    1 mm, a hard contact (the sole sinks 0.24 mm on average in single support
    at 1 m/s). With 0.95 at first touch a lightly loaded flat foot (single
    support at 1.9 m/s, 0.2-0.45 m g) rested its heel at zero penetration and
    switched it on and off every timestep: its force jumped by 0.05 m g per
    0.5 ms on average (0.3 m g at the 99th percentile), against 0.001 m g now.
  - cone elliptic, impratio 10: the friction cone is enforced nearly as hard as
    the normal force, so a stance foot does not creep.
  - friction 1.0 on the contacts: above the optimiser's mu = 0.7 (params.py),
    so a gait that respects mu = 0.7 has a margin against slip in simulation.
  - heel and toe spheres of radius 5 mm whose lowest point is the contact site
    of the sole (site z = 0 <=> sphere touches the floor when the foot is flat).
-->
<mujoco model="armswing_biped2d">
  <compiler angle="radian" autolimits="true" inertiafromgeom="auto"/>
  <option timestep="0.0005" integrator="implicitfast" cone="elliptic" impratio="10" gravity="0 0 -9.81"/>
  <size memory="1M"/>

  <visual>
    <global offwidth="1280" offheight="720"/>
    <quality shadowsize="1024"/>
    <map znear="0.05"/>
  </visual>

  <default>
    <joint type="hinge" axis="0 1 0" damping="0" armature="0"/>
    <geom contype="0" conaffinity="0" group="1" density="0"/>
    <motor gear="1" ctrllimited="true"/>
    <default class="contact">
      <geom type="sphere" size="0.005" contype="1" conaffinity="0" condim="3" group="2"
            friction="1.0 0.005 0.0001" solref="0.001 6" solimp="0.9 0.99 0.001" rgba="0.9 0.2 0.2 1"/>
    </default>
    <default class="leg_1"><geom rgba="0.25 0.45 0.85 1"/></default>
    <default class="leg_2"><geom rgba="0.85 0.55 0.25 1"/></default>
    <default class="arm_1"><geom rgba="0.35 0.6 0.95 1"/></default>
    <default class="arm_2"><geom rgba="0.95 0.65 0.35 1"/></default>
  </default>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.7 0.85" rgb2="0.15 0.2 0.3" width="256" height="256"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.84 0.86" rgb2="0.7 0.72 0.75" width="512" height="512" mark="edge" markrgb="0.5 0.5 0.5"/>
    <material name="floor" texture="grid" texrepeat="1 1" texuniform="true" reflectance="0"/>
    <material name="torso" rgba="0.6 0.62 0.66 1"/>
  </asset>

  <worldbody>
    <light name="key" pos="0 -2 4" dir="0 0.5 -1" directional="true" castshadow="false" diffuse="0.8 0.8 0.8"/>
    <light name="fill" pos="0 2 3" dir="0 -0.5 -1" directional="true" castshadow="false" diffuse="0.3 0.3 0.3"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="floor" contype="0" conaffinity="1" group="0"
          friction="1.0 0.005 0.0001" solref="0.001 6" solimp="0.9 0.99 0.001"/>

    <!-- torso (trunk + head); its frame is at the hip, 0.392 + 0.392 + 0.06425 above the floor -->
    <body name="torso" pos="0 0 0.84825">
      <joint name="root_x" type="slide" axis="1 0 0"/>
      <joint name="root_z" type="slide" axis="0 0 1"/>
      <joint name="root_pitch" type="hinge" axis="0 1 0"/>
      <inertial pos="0 0 0.2013" mass="24.97" diaginertia="0.6848 0.6848 0.6848"/>
      <camera name="side" mode="trackcom" pos="0 -3.2 0.1" xyaxes="1 0 0 0 0 1" fovy="45"/>
      <geom name="trunk" type="capsule" fromto="0 0 0.02 0 0 0.5428" size="0.09" material="torso"/>
      <geom name="head" type="sphere" pos="0 0 0.68" size="0.1" material="torso"/>
      <site name="hip" pos="0 0 0" size="0.01" group="3"/>
      <site name="shoulder" pos="0 0 0.5428" size="0.01" group="3"/>

      <body name="femur_1" pos="0 0.09 0" childclass="leg_1">
        <joint name="hip_1"/>
        <inertial pos="0 0 -0.1685" mass="5.025" diaginertia="0.0664 0.0664 0.0664"/>
        <geom name="femur_1" type="capsule" fromto="0 0 0 0 0 -0.392" size="0.05"/>
        <body name="tibia_1" pos="0 0 -0.392">
          <joint name="knee_1"/>
          <inertial pos="0 0 -0.1685" mass="2.188" diaginertia="0.0276 0.0276 0.0276"/>
          <geom name="tibia_1" type="capsule" fromto="0 0 0 0 0 -0.392" size="0.04"/>
          <body name="foot_1" pos="0 0 -0.392">
            <joint name="ankle_1"/>
            <inertial pos="0.0135 0 -0.03212" mass="0.678" diaginertia="0.00175 0.00175 0.00175"/>
            <geom name="foot_1" type="box" pos="0.0315 0 -0.0443" size="0.1035 0.04 0.02"/>
            <geom name="heel_1" class="contact" pos="-0.072 0 -0.05925"/>
            <geom name="toe_1" class="contact" pos="0.135 0 -0.05925"/>
            <site name="heel_1" pos="-0.072 0 -0.06425" size="0.008" group="3"/>
            <site name="toe_1" pos="0.135 0 -0.06425" size="0.008" group="3"/>
          </body>
        </body>
      </body>

      <body name="femur_2" pos="0 -0.09 0" childclass="leg_2">
        <joint name="hip_2"/>
        <inertial pos="0 0 -0.1685" mass="5.025" diaginertia="0.0664 0.0664 0.0664"/>
        <geom name="femur_2" type="capsule" fromto="0 0 0 0 0 -0.392" size="0.05"/>
        <body name="tibia_2" pos="0 0 -0.392">
          <joint name="knee_2"/>
          <inertial pos="0 0 -0.1685" mass="2.188" diaginertia="0.0276 0.0276 0.0276"/>
          <geom name="tibia_2" type="capsule" fromto="0 0 0 0 0 -0.392" size="0.04"/>
          <body name="foot_2" pos="0 0 -0.392">
            <joint name="ankle_2"/>
            <inertial pos="0.0135 0 -0.03212" mass="0.678" diaginertia="0.00175 0.00175 0.00175"/>
            <geom name="foot_2" type="box" pos="0.0315 0 -0.0443" size="0.1035 0.04 0.02"/>
            <geom name="heel_2" class="contact" pos="-0.072 0 -0.05925"/>
            <geom name="toe_2" class="contact" pos="0.135 0 -0.05925"/>
            <site name="heel_2" pos="-0.072 0 -0.06425" size="0.008" group="3"/>
            <site name="toe_2" pos="0.135 0 -0.06425" size="0.008" group="3"/>
          </body>
        </body>
      </body>

      <body name="arm_1" pos="0 0.2 0.5428" childclass="arm_1">
        <joint name="shoulder_1"/>
        <inertial pos="0 0 -0.2418" mass="2.15" diaginertia="0.0578 0.0578 0.0578"/>
        <geom name="arm_1" type="capsule" fromto="0 0 0 0 0 -0.586" size="0.035"/>
      </body>
      <body name="arm_2" pos="0 -0.2 0.5428" childclass="arm_2">
        <joint name="shoulder_2"/>
        <inertial pos="0 0 -0.2418" mass="2.15" diaginertia="0.0578 0.0578 0.0578"/>
        <geom name="arm_2" type="capsule" fromto="0 0 0 0 0 -0.586" size="0.035"/>
      </body>
    </body>
  </worldbody>

  <!-- joint torques in N m (gear 1); ranges equal params.RobotLimits torque limits -->
  <actuator>
    <motor name="hip_1" joint="hip_1" ctrlrange="-150 150"/>
    <motor name="knee_1" joint="knee_1" ctrlrange="-150 150"/>
    <motor name="ankle_1" joint="ankle_1" ctrlrange="-150 150"/>
    <motor name="hip_2" joint="hip_2" ctrlrange="-150 150"/>
    <motor name="knee_2" joint="knee_2" ctrlrange="-150 150"/>
    <motor name="ankle_2" joint="ankle_2" ctrlrange="-150 150"/>
    <motor name="shoulder_1" joint="shoulder_1" ctrlrange="-60 60"/>
    <motor name="shoulder_2" joint="shoulder_2" ctrlrange="-60 60"/>
  </actuator>
</mujoco>
