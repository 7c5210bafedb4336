<?xml version="1.0"?>
<!-- A biglide (planar 2-PRR with collinear sliders), written by hand as an example of a
     closed-loop robot of your own for pkm-kinematics.

     Two carriages slide along the x axis of base_link (actuated prismatic joints rho1, rho2,
     positions in m from A0 = (-0.3, 0, 0) and B0 = (0.3, 0, 0)); each carries a link of length
     L = 0.5 m on a passive revolute joint (a1, a2, about z). The tree ends in two frames,
     `tool` at the tip of link_1 and `tip_2` at the tip of link_2; biglide.closures.yaml
     closes the loop by making their origins coincide ('3d').

     At rho1 = rho2 = 0 (and a1 = a2 = 0) the loop is closed with the tool at (0, 0.4, 0) m:
     link_1 points along (0.6, 0.8), link_2 along (-0.6, 0.8) (the yaw of a1's origin is
     atan2(0.4, 0.3) = 0.927295218 rad). -->
<robot name="biglide">
  <material name="rail"><color rgba="0.55 0.57 0.6 1"/></material>
  <material name="carriage"><color rgba="0.15 0.35 0.75 1"/></material>
  <material name="link_1"><color rgba="0.95 0.55 0.1 1"/></material>
  <material name="link_2"><color rgba="0.2 0.7 0.3 1"/></material>
  <material name="tool"><color rgba="0.85 0.1 0.1 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 -0.03" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.00166667" ixy="0" ixz="0" iyy="0.600167" iyz="0" izz="0.6015"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.03" rpy="0 0 0"/>
      <geometry><box size="1.2 0.06 0.02"/></geometry>
      <material name="rail"/>
    </visual>
  </link>
  <link name="carriage_1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000166667" ixy="0" ixz="0" iyy="0.000433333" iyz="0" izz="0.000566667"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.1 0.06 0.02"/></geometry>
      <material name="carriage"/>
    </visual>
  </link>
  <link name="carriage_2">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000166667" ixy="0" ixz="0" iyy="0.000433333" iyz="0" izz="0.000566667"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.1 0.06 0.02"/></geometry>
      <material name="carriage"/>
    </visual>
  </link>
  <link name="link_1">
    <inertial>
      <origin xyz="0.25 0 0.02" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="3.25e-05" ixy="0" ixz="0" iyy="0.00626" iyz="0" izz="0.0062725"/>
    </inertial>
    <visual>
      <origin xyz="0.25 0 0.02" rpy="0 0 0"/>
      <geometry><box size="0.5 0.03 0.02"/></geometry>
      <material name="link_1"/>
    </visual>
  </link>
  <link name="link_2">
    <inertial>
      <origin xyz="0.25 0 0.04" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="3.25e-05" ixy="0" ixz="0" iyy="0.00626" iyz="0" izz="0.0062725"/>
    </inertial>
    <visual>
      <origin xyz="0.25 0 0.04" rpy="0 0 0"/>
      <geometry><box size="0.5 0.03 0.02"/></geometry>
      <material name="link_2"/>
    </visual>
  </link>
  <link name="tool"/>
  <link name="tip_2"/>
  <joint name="rho1" type="prismatic">
    <parent link="base_link"/>
    <child link="carriage_1"/>
    <origin xyz="-0.3 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.15" upper="0.15" effort="100" velocity="0.5"/>
  </joint>
  <joint name="a1" type="revolute">
    <parent link="carriage_1"/>
    <child link="link_1"/>
    <origin xyz="0 0 0" rpy="0 0 0.927295218002"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="10" velocity="5"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="link_1"/>
    <child link="tool"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="rho2" type="prismatic">
    <parent link="base_link"/>
    <child link="carriage_2"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.15" upper="0.15" effort="100" velocity="0.5"/>
  </joint>
  <joint name="a2" type="revolute">
    <parent link="carriage_2"/>
    <child link="link_2"/>
    <origin xyz="0 0 0" rpy="0 0 2.214297435588"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="10" velocity="5"/>
  </joint>
  <joint name="tip_2_joint" type="fixed">
    <parent link="link_2"/>
    <child link="tip_2"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
  </joint>
</robot>
