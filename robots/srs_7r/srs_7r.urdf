<?xml version="1.0"?>
<!-- S-R-S 7-joint arm (spherical shoulder, elbow, spherical wrist), with the link lengths of a KUKA LBR iiwa 14:
     shoulder 0.36 m above the base, upper arm 0.42 m, forearm 0.40 m, wrist to flange 0.126 m. At every pose the
     axes of joints 1-3 meet in the shoulder point and those of joints 5-7 in the wrist point. -->
<!-- Written for ftarm. Licence: BSD-3-Clause (same as the ftarm project). -->
<robot name="srs_7r">
  <material name="grey"><color rgba="0.6 0.6 0.6 1"/></material>
  <material name="blue"><color rgba="0.2 0.4 0.8 1"/></material>
  <material name="orange"><color rgba="0.9 0.5 0.1 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.07875" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.0146688" ixy="0" ixz="0" iyy="0.0146688" iyz="0" izz="0.0128"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.07875" rpy="0 0 0"/>
      <geometry><cylinder radius="0.08" length="0.1575"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.1575" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967059728390360" upper="2.967059728390360" effort="100.0" velocity="1.5"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.10125" rpy="0 0 0"/>
      <mass value="3.5"/>
      <inertia ixx="0.015657" ixy="0" ixz="0" iyy="0.015657" iyz="0" izz="0.00739375"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.10125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.065" length="0.2025"/></geometry>
      <material name="blue"/>
    </visual>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.2025" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.094395102393195" upper="2.094395102393195" effort="100.0" velocity="1.5"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0 0 0.10225" rpy="0 0 0"/>
      <mass value="3.1"/>
      <inertia ixx="0.0135936" ixy="0" ixz="0" iyy="0.0135936" iyz="0" izz="0.00558"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.10225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.2045"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 0 0.2045" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967059728390360" upper="2.967059728390360" effort="100.0" velocity="1.5"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0 0 0.10775" rpy="0 0 0"/>
      <mass value="2.7"/>
      <inertia ixx="0.0124909" ixy="0" ixz="0" iyy="0.0124909" iyz="0" izz="0.00408375"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.10775" rpy="0 0 0"/>
      <geometry><cylinder radius="0.055" length="0.2155"/></geometry>
      <material name="blue"/>
    </visual>
  </link>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0 0 0.2155" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.094395102393195" upper="2.094395102393195" effort="100.0" velocity="1.5"/>
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="0 0 0.09225" rpy="0 0 0"/>
      <mass value="2.3"/>
      <inertia ixx="0.00796188" ixy="0" ixz="0" iyy="0.00796188" iyz="0" izz="0.002875"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.09225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.1845"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0 0.1845" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.967059728390360" upper="2.967059728390360" effort="100.0" velocity="1.5"/>
  </joint>
  <link name="link5">
    <inertial>
      <origin xyz="0 0 0.10775" rpy="0 0 0"/>
      <mass value="1.9"/>
      <inertia ixx="0.00831491" ixy="0" ixz="0" iyy="0.00831491" iyz="0" izz="0.00192375"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.10775" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.2155"/></geometry>
      <material name="blue"/>
    </visual>
  </link>
  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 0.2155" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.094395102393195" upper="2.094395102393195" effort="100.0" velocity="1.5"/>
  </joint>
  <link name="link6">
    <inertial>
      <origin xyz="0 0 0.0405" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.00142013" ixy="0" ixz="0" iyy="0.00142013" iyz="0" izz="0.0012"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0405" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.081"/></geometry>
      <material name="orange"/>
    </visual>
  </link>
  <joint name="joint7" type="revolute">
    <parent link="link6"/>
    <child link="link7"/>
    <origin xyz="0 0 0.081" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.054326190990077" upper="3.054326190990077" effort="100.0" velocity="1.5"/>
  </joint>
  <link name="link7">
    <inertial>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <mass value="1.1"/>
      <inertia ixx="0.0005225" ixy="0" ixz="0" iyy="0.0005225" iyz="0" izz="0.00067375"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.045"/></geometry>
      <material name="blue"/>
    </visual>
  </link>
  <joint name="flange_joint" type="fixed">
    <parent link="link7"/>
    <child link="flange"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
  </joint>
  <link name="flange">
    <inertial>
      <origin xyz="0 0 0.005" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1.45833e-08" ixy="0" ixz="0" iyy="1.45833e-08" iyz="0" izz="1.25e-08"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.01 0.01 0.01"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
</robot>
