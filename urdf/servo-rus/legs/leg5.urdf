<?xml version="1.0"?>
<robot name="leg5">
  <link name="leg5_base">
    <visual name="leg5_base_visual0">
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><box size="0.02 0.040000000000000001 0.029999999999999999"/></geometry>
      <material name="leg5_base_mat0"><color rgba="0.55000000000000004 0.56999999999999995 0.59999999999999998 1"/></material>
    </visual>
  </link>
  <link name="leg5_crank">
    <inertial>
      <origin xyz="0.0060000000000000001 0 0" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="1.9999999999999999e-06" ixy="0" ixz="0" iyy="2.2000000000000001e-06" iyz="0" izz="3.9999999999999998e-06"/>
    </inertial>
    <visual name="leg5_crank_visual0">
      <origin xyz="0.012500000000000001 0 0" rpy="0 0 0"/>
      <geometry><box size="0.025000000000000001 0.0080000000000000002 0.0040000000000000001"/></geometry>
      <material name="leg5_crank_mat0"><color rgba="0.55000000000000004 0.56999999999999995 0.59999999999999998 1"/></material>
    </visual>
  </link>
  <link name="leg5_cross">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.002"/>
      <inertia ixx="4.9999999999999998e-08" ixy="0" ixz="0" iyy="4.9999999999999998e-08" iyz="0" izz="4.9999999999999998e-08"/>
    </inertial>
    <visual name="leg5_cross_visual0">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><sphere radius="0.0060000000000000001"/></geometry>
      <material name="leg5_cross_mat0"><color rgba="0.25 0.29999999999999999 0.34999999999999998 1"/></material>
    </visual>
  </link>
  <link name="leg5_rod">
    <inertial>
      <origin xyz="0 0 0.080000000000000002" rpy="0 0 0"/>
      <mass value="0.012"/>
      <inertia ixx="2.5999999999999998e-05" ixy="0" ixz="0" iyy="2.5999999999999998e-05" iyz="0" izz="2e-08"/>
    </inertial>
    <visual name="leg5_rod_visual0">
      <origin xyz="0 0 0.080000000000000002" rpy="0 0 0"/>
      <geometry><cylinder radius="0.002" length="0.16"/></geometry>
      <material name="leg5_rod_mat0"><color rgba="0.75 0.77000000000000002 0.80000000000000004 1"/></material>
    </visual>
  </link>
  <link name="leg5_ball1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.002"/>
      <inertia ixx="4.9999999999999998e-08" ixy="0" ixz="0" iyy="4.9999999999999998e-08" iyz="0" izz="4.9999999999999998e-08"/>
    </inertial>
    <visual name="leg5_ball1_visual0">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><sphere radius="0.0060000000000000001"/></geometry>
      <material name="leg5_ball1_mat0"><color rgba="0.25 0.29999999999999999 0.34999999999999998 1"/></material>
    </visual>
  </link>
  <link name="leg5_ball2">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.002"/>
      <inertia ixx="4.9999999999999998e-08" ixy="0" ixz="0" iyy="4.9999999999999998e-08" iyz="0" izz="4.9999999999999998e-08"/>
    </inertial>
  </link>
  <link name="leg5_tip">
  </link>
  <joint name="leg5_crank" type="revolute">
    <parent link="leg5_base"/>
    <child link="leg5_crank"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.3999999999999999" upper="1.3999999999999999" effort="1.1000000000000001" velocity="7"/>
    <dynamics damping="0.002"/>
  </joint>
  <joint name="leg5_u1" type="revolute">
    <parent link="leg5_crank"/>
    <child link="leg5_cross"/>
    <origin xyz="0.025000000000000001 0 0" rpy="3.1415926535897931 -1.3016416254101324 1.5176936962769236"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.2" upper="1.2" effort="0" velocity="0"/>
  </joint>
  <joint name="leg5_u2" type="revolute">
    <parent link="leg5_cross"/>
    <child link="leg5_rod"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.2" upper="1.2" effort="0" velocity="0"/>
  </joint>
  <joint name="leg5_s1" type="revolute">
    <parent link="leg5_rod"/>
    <child link="leg5_ball1"/>
    <origin xyz="0 0 0.16" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="0" velocity="0"/>
  </joint>
  <joint name="leg5_s2" type="revolute">
    <parent link="leg5_ball1"/>
    <child link="leg5_ball2"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="0" velocity="0"/>
  </joint>
  <joint name="leg5_s3" type="revolute">
    <parent link="leg5_ball2"/>
    <child link="leg5_tip"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="0" velocity="0"/>
  </joint>
</robot>
