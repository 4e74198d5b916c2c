<?xml version="1.0"?>
<robot name="leg2">
  <link name="leg2_base">
    <visual name="leg2_base_visual0">
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><box size="0.02 0.040000000000000001 0.029999999999999999"/></geometry>
      <material name="leg2_base_mat0"><color rgba="0.55000000000000004 0.56999999999999995 0.59999999999999998 1"/></material>
    </visual>
  </link>
  <link name="leg2_crank">
    <inertial>
      <origin xyz="0.0060000000000000001 0 0" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="1.9999999999999999e-06" ixy="0" ixz="0" iyy="2.2000000000000001e-06" iyz="0" izz="3.9999999999999998e-06"/>
    </inertial>
    <visual name="leg2_crank_visual0">
      <origin xyz="0.012500000000000001 0 0" rpy="0 0 0"/>
      <geometry><box size="0.025000000000000001 0.0080000000000000002 0.0040000000000000001"/></geometry>
      <material name="leg2_crank_mat0"><color rgba="0.55000000000000004 0.56999999999999995 0.59999999999999998 1"/></material>
    </visual>
  </link>
  <link name="leg2_cross">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.002"/>
      <inertia ixx="4.9999999999999998e-08" ixy="0" ixz="0" iyy="4.9999999999999998e-08" iyz="0" izz="4.9999999999999998e-08"/>
    </inertial>
    <visual name="leg2_cross_visual0">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><sphere radius="0.0060000000000000001"/></geometry>
      <material name="leg2_cross_mat0"><color rgba="0.25 0.29999999999999999 0.34999999999999998 1"/></material>
    </visual>
  </link>
  <link name="leg2_rod">
    <inertial>
      <origin xyz="0 0 0.080000000000000002" rpy="0 0 0"/>
      <mass value="0.012"/>
      <inertia ixx="2.5999999999999998e-05" ixy="0" ixz="0" iyy="2.5999999999999998e-05" iyz="0" izz="2e-08"/>
    </inertial>
    <visual name="leg2_rod_visual0">
      <origin xyz="0 0 0.080000000000000002" rpy="0 0 0"/>
      <geometry><cylinder radius="0.002" length="0.16"/></geometry>
      <material name="leg2_rod_mat0"><color rgba="0.75 0.77000000000000002 0.80000000000000004 1"/></material>
    </visual>
  </link>
  <link name="leg2_ball1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.002"/>
      <inertia ixx="4.9999999999999998e-08" ixy="0" ixz="0" iyy="4.9999999999999998e-08" iyz="0" izz="4.9999999999999998e-08"/>
    </inertial>
    <visual name="leg2_ball1_visual0">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><sphere radius="0.0060000000000000001"/></geometry>
      <material name="leg2_ball1_mat0"><color rgba="0.25 0.29999999999999999 0.34999999999999998 1"/></material>
    </visual>
  </link>
  <link name="leg2_ball2">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.002"/>
      <inertia ixx="4.9999999999999998e-08" ixy="0" ixz="0" iyy="4.9999999999999998e-08" iyz="0" izz="4.9999999999999998e-08"/>
    </inertial>
  </link>
  <link name="leg2_tip">
  </link>
  <joint name="leg2_crank" type="revolute">
    <parent link="leg2_base"/>
    <child link="leg2_crank"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.3999999999999999" upper="1.3999999999999999" effort="1.1000000000000001" velocity="7"/>
    <dynamics damping="0.002"/>
  </joint>
  <joint name="leg2_u1" type="revolute">
    <parent link="leg2_crank"/>
    <child link="leg2_cross"/>
    <origin xyz="0.025000000000000001 0 0" rpy="2.3879607623636779e-17 -1.3016416254101322 -1.6238989573128695"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.2" upper="1.2" effort="0" velocity="0"/>
  </joint>
  <joint name="leg2_u2" type="revolute">
    <parent link="leg2_cross"/>
    <child link="leg2_rod"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.2" upper="1.2" effort="0" velocity="0"/>
  </joint>
  <joint name="leg2_s1" type="revolute">
    <parent link="leg2_rod"/>
    <child link="leg2_ball1"/>
    <origin xyz="0 0 0.16" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="0" velocity="0"/>
  </joint>
  <joint name="leg2_s2" type="revolute">
    <parent link="leg2_ball1"/>
    <child link="leg2_ball2"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="0" velocity="0"/>
  </joint>
  <joint name="leg2_s3" type="revolute">
    <parent link="leg2_ball2"/>
    <child link="leg2_tip"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="0" velocity="0"/>
  </joint>
</robot>
