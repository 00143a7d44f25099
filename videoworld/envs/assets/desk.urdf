<?xml version="1.0"?>
<!-- CALVIN-like desk for the VideoWorld reproduction (our own geometry, not CALVIN's files).
     World frame: x to the right as seen by the static camera, y away from the robot, z up.
     Table top surface at z = 0.44. Articulations (CALVIN names): drawer (prismatic toward the
     robot, 0..0.22 m), switch (prismatic along (0, 0.5, 0.866), 0..0.088 m), button (prismatic
     down, 0..0.02 m), sliding door (prismatic along x, 0..0.30 m). The lightbulb and the LED are
     fixed links whose colour the environment changes. -->
<robot name="videoworld_desk">
  <material name="wood"><color rgba="0.62 0.46 0.30 1"/></material>
  <material name="cabinet"><color rgba="0.80 0.76 0.66 1"/></material>
  <material name="drawer"><color rgba="0.48 0.34 0.22 1"/></material>
  <material name="dark"><color rgba="0.18 0.18 0.20 1"/></material>
  <material name="door"><color rgba="0.40 0.52 0.62 1"/></material>
  <material name="white"><color rgba="0.95 0.95 0.95 1"/></material>

  <link name="desk">
    <inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>
    <!-- table top -->
    <visual><origin xyz="0 0.01 0.42"/><geometry><box size="1.10 0.60 0.04"/></geometry><material name="wood"/></visual>
    <collision><origin xyz="0 0.01 0.42"/><geometry><box size="1.10 0.60 0.04"/></geometry></collision>
    <!-- legs -->
    <visual><origin xyz="-0.52 -0.28 0.20"/><geometry><box size="0.04 0.04 0.40"/></geometry><material name="wood"/></visual>
    <visual><origin xyz="-0.52 0.28 0.20"/><geometry><box size="0.04 0.04 0.40"/></geometry><material name="wood"/></visual>
    <visual><origin xyz="0.52 -0.28 0.20"/><geometry><box size="0.04 0.04 0.40"/></geometry><material name="wood"/></visual>
    <visual><origin xyz="0.52 0.28 0.20"/><geometry><box size="0.04 0.04 0.40"/></geometry><material name="wood"/></visual>
    <!-- drawer housing under the top (sides, bottom, back) -->
    <visual><origin xyz="0.115 -0.01 0.31"/><geometry><box size="0.01 0.58 0.18"/></geometry><material name="wood"/></visual>
    <visual><origin xyz="0.465 -0.01 0.31"/><geometry><box size="0.01 0.58 0.18"/></geometry><material name="wood"/></visual>
    <visual><origin xyz="0.29 -0.01 0.215"/><geometry><box size="0.36 0.58 0.01"/></geometry><material name="wood"/></visual>
    <collision><origin xyz="0.29 -0.01 0.215"/><geometry><box size="0.36 0.58 0.01"/></geometry></collision>
    <!-- cabinet at the back -->
    <visual><origin xyz="-0.20 0.22 0.53"/><geometry><box size="0.64 0.18 0.18"/></geometry><material name="cabinet"/></visual>
    <collision><origin xyz="-0.20 0.22 0.53"/><geometry><box size="0.64 0.18 0.18"/></geometry></collision>
    <!-- switch plate, tilted 60 deg about x: its long axis is (0, 0.5, 0.866) -->
    <visual><origin xyz="0.30 0.10 0.52" rpy="1.0472 0 0"/><geometry><box size="0.10 0.18 0.02"/></geometry><material name="cabinet"/></visual>
    <collision><origin xyz="0.30 0.10 0.52" rpy="1.0472 0 0"/><geometry><box size="0.10 0.18 0.02"/></geometry></collision>
    <!-- button housing -->
    <visual><origin xyz="-0.34 -0.06 0.45"/><geometry><box size="0.09 0.09 0.02"/></geometry><material name="cabinet"/></visual>
    <collision><origin xyz="-0.34 -0.06 0.45"/><geometry><box size="0.09 0.09 0.02"/></geometry></collision>
  </link>

  <link name="drawer">
    <inertial><origin xyz="0 0.2 -0.03"/><mass value="1.0"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.02"/></inertial>
    <visual><origin xyz="0 -0.01 0"/><geometry><box size="0.33 0.02 0.15"/></geometry><material name="drawer"/></visual>
    <collision><origin xyz="0 -0.01 0"/><geometry><box size="0.33 0.02 0.15"/></geometry></collision>
    <visual><origin xyz="0 0.24 -0.065"/><geometry><box size="0.32 0.48 0.01"/></geometry><material name="drawer"/></visual>
    <collision><origin xyz="0 0.24 -0.065"/><geometry><box size="0.32 0.48 0.01"/></geometry></collision>
    <visual><origin xyz="-0.155 0.24 -0.035"/><geometry><box size="0.01 0.48 0.07"/></geometry><material name="drawer"/></visual>
    <collision><origin xyz="-0.155 0.24 -0.035"/><geometry><box size="0.01 0.48 0.07"/></geometry></collision>
    <visual><origin xyz="0.155 0.24 -0.035"/><geometry><box size="0.01 0.48 0.07"/></geometry><material name="drawer"/></visual>
    <collision><origin xyz="0.155 0.24 -0.035"/><geometry><box size="0.01 0.48 0.07"/></geometry></collision>
    <visual><origin xyz="0 0.475 -0.035"/><geometry><box size="0.32 0.01 0.07"/></geometry><material name="drawer"/></visual>
    <collision><origin xyz="0 0.475 -0.035"/><geometry><box size="0.32 0.01 0.07"/></geometry></collision>
  </link>
  <joint name="drawer_joint" type="prismatic">
    <parent link="desk"/><child link="drawer"/>
    <origin xyz="0.29 -0.31 0.30"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.22" effort="100" velocity="1"/>
  </joint>

  <link name="drawer_handle">
    <inertial><mass value="0.1"/><inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial>
    <visual><geometry><box size="0.16 0.016 0.016"/></geometry><material name="dark"/></visual>
    <collision><geometry><box size="0.16 0.016 0.016"/></geometry></collision>
    <visual><origin xyz="-0.07 0.033 0"/><geometry><box size="0.012 0.05 0.012"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="-0.07 0.033 0"/><geometry><box size="0.012 0.05 0.012"/></geometry></collision>
    <visual><origin xyz="0.07 0.033 0"/><geometry><box size="0.012 0.05 0.012"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.07 0.033 0"/><geometry><box size="0.012 0.05 0.012"/></geometry></collision>
  </link>
  <joint name="drawer_handle_joint" type="fixed">
    <parent link="drawer"/><child link="drawer_handle"/><origin xyz="0 -0.078 0.05"/>
  </joint>

  <link name="switch">
    <inertial><mass value="0.1"/><inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial>
    <visual><origin xyz="0 -0.044 0.03"/><geometry><box size="0.06 0.02 0.04"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 -0.044 0.03"/><geometry><box size="0.06 0.02 0.04"/></geometry></collision>
  </link>
  <joint name="switch_joint" type="prismatic">
    <parent link="desk"/><child link="switch"/>
    <origin xyz="0.30 0.10 0.52" rpy="1.0472 0 0"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.088" effort="100" velocity="1"/>
  </joint>

  <link name="button">
    <inertial><mass value="0.1"/><inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial>
    <visual><origin xyz="0 0 0.015"/><geometry><cylinder radius="0.025" length="0.03"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0.015"/><geometry><cylinder radius="0.025" length="0.03"/></geometry></collision>
  </link>
  <joint name="button_joint" type="prismatic">
    <parent link="desk"/><child link="button"/>
    <origin xyz="-0.34 -0.06 0.46"/><axis xyz="0 0 -1"/>
    <limit lower="0" upper="0.02" effort="100" velocity="1"/>
  </joint>

  <link name="slide_door">
    <inertial><mass value="0.5"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
    <visual><geometry><box size="0.30 0.01 0.16"/></geometry><material name="door"/></visual>
    <collision><geometry><box size="0.30 0.01 0.16"/></geometry></collision>
    <visual><origin xyz="0.12 -0.01 0"/><geometry><box size="0.02 0.012 0.05"/></geometry><material name="dark"/></visual>
  </link>
  <joint name="slide_door_joint" type="prismatic">
    <parent link="desk"/><child link="slide_door"/>
    <origin xyz="-0.36 0.124 0.53"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.30" effort="100" velocity="1"/>
  </joint>

  <link name="lightbulb">
    <inertial><mass value="0.05"/><inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial>
    <visual><geometry><sphere radius="0.035"/></geometry><material name="white"/></visual>
  </link>
  <joint name="lightbulb_joint" type="fixed">
    <parent link="desk"/><child link="lightbulb"/><origin xyz="0.06 0.22 0.655"/>
  </joint>

  <link name="led">
    <inertial><mass value="0.05"/><inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial>
    <visual><geometry><box size="0.08 0.08 0.012"/></geometry><material name="white"/></visual>
  </link>
  <joint name="led_joint" type="fixed">
    <parent link="desk"/><child link="led"/><origin xyz="-0.40 0.22 0.626"/>
  </joint>
</robot>
