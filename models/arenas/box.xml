<mujoco model="box_arena">
  <compiler angle="radian"/>

  <visual>
    <headlight ambient="0.25 0.25 0.25" diffuse="0.35 0.35 0.35"/>
  </visual>

  <default>
    <default class="wall">
      <geom type="box" contype="0" conaffinity="2" material="wall"/>
    </default>
    <default class="obstacle">
      <geom contype="0" conaffinity="2" material="obstacle"/>
    </default>
    <default class="loose">
      <geom contype="3" conaffinity="3" material="loose"/>
    </default>
  </default>

  <asset>
    <texture type="skybox" colorspace="auto" name="skybox" builtin="gradient" rgb1="0.3 0.5 0.7" rgb2="0 0 0" width="512" height="3072"/>
    <texture type="2d" colorspace="auto" name="grid" builtin="checker" mark="edge" rgb1="0.82 0.82 0.8" rgb2="0.74 0.74 0.72" markrgb="0.6 0.6 0.6" width="300" height="300"/>
    <material name="floor" texture="grid" texrepeat="10 10" texuniform="true" specular="0.05"/>
    <material name="wall" rgba="0.55 0.45 0.35 1"/>
    <material name="obstacle" rgba="0.2 0.5 0.8 1"/>
    <material name="mover" rgba="0.85 0.6 0.1 1"/>
    <material name="loose" rgba="0.3 0.7 0.3 1"/>
  </asset>

  <worldbody>
    <geom name="floor" size="0.9 0.9 0.05" pos="0.3 0.4 0" type="plane" material="floor"/>
    <geom name="wall_0" class="wall" size="0.32 0.01 0.075" pos="0.3 -0.01 0.075"/>
    <geom name="wall_1" class="wall" size="0.42 0.01 0.075" pos="0.61 0.4 0.075" quat="0.707107 0 0 0.707107"/>
    <geom name="wall_2" class="wall" size="0.32 0.01 0.075" pos="0.3 0.81 0.075" quat="0 0 0 1"/>
    <geom name="wall_3" class="wall" size="0.42 0.01 0.075" pos="-0.01 0.4 0.075" quat="0.707107 0 0 -0.707107"/>
    <camera name="top" pos="0.3 0.4 1" fovy="50"/>
    <light name="sun" pos="0.3 0.4 3" diffuse="0.45 0.45 0.45"/>
  </worldbody>
</mujoco>
