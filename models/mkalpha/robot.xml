<mujoco model="mkalpha">
  <compiler angle="radian"/>

  <option timestep="0.025" integrator="implicitfast"/>

  <default>
    <default class="mkalpha">
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="bumper">
        <geom contype="2" conaffinity="2" condim="1" group="3" gap="0.005" rgba="0.9 0.3 0.2 0.15"/>
      </default>
      <default class="wheel">
        <joint armature="0.0001" axis="0 1 0"/>
        <geom group="3"/>
      </default>
      <default class="caster">
        <geom condim="1" group="3" priority="1" friction="0 0 0"/>
      </default>
      <default class="ir_sensor">
        <site size="0.004 0.007 0.002" type="box" group="4" rgba="0.1 0.1 0.9 1"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="mkalpha_shell" rgba="0.28 0.28 0.32 1"/>
    <material name="mkalpha_wheel" rgba="0.1 0.1 0.1 1"/>
  </asset>

  <worldbody>
    <body name="mkalpha" childclass="mkalpha">
      <geom name="shell" class="visual" size="0.05 0.05" pos="0 0 0.055" type="cylinder" mass="0.12" material="mkalpha_shell"/>
      <geom name="battery" class="visual" size="0.03 0.025 0.012" pos="0 0 0.019" type="box" rgba="0.2 0.2 0.25 1" mass="0.18"/>
      <geom name="nose" class="visual" size="0.01 0.004 0.002" pos="0.038 0 0.107" type="box" rgba="0.9 0.2 0.2 1"/>
      <geom name="bumper" class="bumper" size="0.05" pos="0 0 0.055" mass="0"/>
      <geom name="caster_front" class="caster" size="0.005" pos="0.04 0 0.005" mass="0.002"/>
      <geom name="caster_back" class="caster" size="0.005" pos="-0.04 0 0.005" mass="0.002"/>
      <site name="ir0_site" class="ir_sensor" pos="0.05 0 0.055" quat="0.707107 0 0.707107 0"/>
      <site name="ir1_site" class="ir_sensor" pos="0.0334565 0.0371572 0.055" quat="0.645974 -0.287606 0.645974 0.287606"/>
      <site name="ir2_site" class="ir_sensor" pos="-0.0489074 0.0103956 0.055" quat="0.0739128 -0.703233 0.0739128 0.703233"/>
      <site name="ir3_site" class="ir_sensor" pos="0.0334565 -0.0371572 0.055" quat="-0.645974 -0.287606 -0.645974 0.287606"/>
      <camera name="follow" quat="0.653281 0.270598 -0.270598 -0.653281" pos="-0.35 0 0.35" mode="trackcom"/>
      <body name="left_wheel" pos="0 0.03 0.015">
        <joint name="left_wheel_joint" class="wheel"/>
        <geom name="left_wheel_tyre" class="wheel" size="0.015" mass="0.01"/>
        <geom name="left_wheel_disc" class="visual" size="0.015 0.004" quat="0.707107 0.707107 0 0" type="cylinder" material="mkalpha_wheel"/>
      </body>
      <body name="right_wheel" pos="0 -0.03 0.015">
        <joint name="right_wheel_joint" class="wheel"/>
        <geom name="right_wheel_tyre" class="wheel" size="0.015" mass="0.01"/>
        <geom name="right_wheel_disc" class="visual" size="0.015 0.004" quat="0.707107 0.707107 0 0" type="cylinder" material="mkalpha_wheel"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="left_wheel_motor" joint="left_wheel_joint" ctrllimited="false" forcelimited="false" dyntype="filterexact" dynprm="0.05" input="pos" biastype="affine" gainprm="0.126" biasprm="0 -0.126 -0.0084"/>
    <general name="right_wheel_motor" joint="right_wheel_joint" ctrllimited="false" forcelimited="false" dyntype="filterexact" dynprm="0.05" input="pos" biastype="affine" gainprm="0.126" biasprm="0 -0.126 -0.0084"/>
  </actuator>

  <sensor>
    <rangefinder site="ir0_site" name="ir0" cutoff="0.1"/>
    <rangefinder site="ir1_site" name="ir1" cutoff="0.1"/>
    <rangefinder site="ir2_site" name="ir2" cutoff="0.1"/>
    <rangefinder site="ir3_site" name="ir3" cutoff="0.1"/>
    <contact geom1="bumper" data="found dist" reduce="mindist" name="bumper_contact"/>
  </sensor>
</mujoco>
