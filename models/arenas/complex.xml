<mujoco model="complex_arena">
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
    <mesh name="pillar_hex_mesh" vertex="0.536933 1.17329 0 0.473294 1.23693 0 0.38636 1.21364 0 0.363067 1.12671 0 0.426706 1.06307 0 0.51364 1.08636 0 0.536933 1.17329 0.15 0.473294 1.23693 0.15 0.38636 1.21364 0.15 0.363067 1.12671 0.15 0.426706 1.06307 0.15 0.51364 1.08636 0.15" face="3 4 10 10 9 3 0 5 1 1 4 3 1 5 4 3 2 1 11 5 0 0 6 11 4 5 11 11 10 4 8 2 3 3 9 8 9 10 7 10 11 7 7 11 6 7 8 9 0 1 7 7 6 0 7 1 2 2 8 7"/>
    <mesh name="pillar_wedge_mesh" vertex="0.85 0.45 0 1.05 0.52 0 0.9 0.62 0 0.85 0.45 0.15 1.05 0.52 0.15 0.9 0.62 0.15" face="2 1 0 3 4 5 4 3 0 0 1 4 0 3 5 5 2 0 5 4 1 1 2 5"/>
  </asset>

  <worldbody>
    <geom name="floor" size="1.4 1.4 0.05" pos="0.7 0.9 0" type="plane" material="floor"/>
    <geom name="wall_0" class="wall" size="0.445 0.01 0.075" pos="0.675 -0.01 0.075"/>
    <geom name="wall_1" class="wall" size="0.250489 0.01 0.075" pos="1.25759 0.168492 0.075" quat="0.908513 0 0 0.417857"/>
    <geom name="wall_2" class="wall" size="0.37 0.01 0.075" pos="1.41 0.7 0.075" quat="0.707107 0 0 0.707107"/>
    <geom name="wall_3" class="wall" size="0.137154 0.01 0.075" pos="1.3164 1.13268 0.075" quat="0.340425 0 0 0.940272"/>
    <geom name="wall_4" class="wall" size="0.137154 0.01 0.075" pos="1.3164 1.26732 0.075" quat="0.940272 0 0 0.340425"/>
    <geom name="wall_5" class="wall" size="0.245 0.01 0.075" pos="1.41 1.575 0.075" quat="0.707107 0 0 0.707107"/>
    <geom name="wall_6" class="wall" size="0.545 0.01 0.075" pos="0.875 1.81 0.075" quat="0 0 0 1"/>
    <geom name="wall_7" class="wall" size="0.250489 0.01 0.075" pos="0.168492 1.65759 0.075" quat="0.346946 0 0 -0.937885"/>
    <geom name="wall_8" class="wall" size="0.67 0.01 0.075" pos="-0.01 0.85 0.075" quat="0.707107 0 0 -0.707107"/>
    <geom name="wall_9" class="wall" size="0.180078 0.01 0.075" pos="0.118753 0.0921913 0.075" quat="0.943628 0 0 -0.331007"/>
    <geom name="pillar_hex" class="wall" type="mesh" mesh="pillar_hex_mesh"/>
    <geom name="pillar_wedge" class="wall" pos="-2.88658e-15 -1.66533e-15 -2.35922e-16" quat="1 0 0 0" type="mesh" mesh="pillar_wedge_mesh"/>
    <camera name="top" pos="0.7 0.9 2.25" fovy="50"/>
    <light name="sun" pos="0.7 0.9 3" diffuse="0.45 0.45 0.45"/>
    <body name="loose_0" pos="0 0 0.05">
      <joint name="loose_0_joint" type="free"/>
      <geom name="loose_0_geom" class="loose" size="0.04 0.03 0.05" type="box" mass="0.15"/>
    </body>
    <body name="loose_1" pos="0 0 0.05">
      <joint name="loose_1_joint" type="free"/>
      <geom name="loose_1_geom" class="loose" size="0.035 0.05" type="cylinder" mass="0.15"/>
    </body>
    <body name="loose_2" pos="0 0 0.05">
      <joint name="loose_2_joint" type="free"/>
      <geom name="loose_2_geom" class="loose" size="0.03 0.03 0.05" type="box" mass="0.15"/>
    </body>
  </worldbody>
</mujoco>
