<?xml version="1.0"?>
<robot name="leg6">
  <link name="leg6_base">
    <visual name="leg6_base_visual0">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><cylinder radius="0.050000000000000003" length="0.029999999999999999"/></geometry>
      <material name="leg6_base_mat0"><color rgba="0.55000000000000004 0.56999999999999995 0.59999999999999998 1"/></material>
    </visual>
  </link>
  <link name="leg6_ball1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.10000000000000001"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/>
    </inertial>
    <visual name="leg6_ball1_visual0">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><sphere radius="0.034999999999999996"/></geometry>
      <material name="leg6_ball1_mat0"><color rgba="0.25 0.29999999999999999 0.34999999999999998 1"/></material>
    </visual>
  </link>
  <link name="leg6_ball2">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.10000000000000001"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/>
    </inertial>
  </link>
  <link name="leg6_thigh">
    <inertial>
      <origin xyz="0 0 0.33000000000000002" rpy="0 0 0"/>
      <mass value="3.5"/>
      <inertia ixx="0.065000000000000002" ixy="0" ixz="0" iyy="0.065000000000000002" iyz="0" izz="0.0030000000000000001"/>
    </inertial>
    <visual name="leg6_thigh_visual0">
      <origin xyz="0 0 0.25" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025000000000000001" length="0.5"/></geometry>
      <material name="leg6_thigh_mat0"><color rgba="0.55000000000000004 0.56999999999999995 0.59999999999999998 1"/></material>
    </visual>
  </link>
  <link name="leg6_shank">
    <inertial>
      <origin xyz="0 0 0.25" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.025000000000000001" ixy="0" ixz="0" iyy="0.025000000000000001" iyz="0" izz="0.00080000000000000004"/>
    </inertial>
    <visual name="leg6_shank_visual0">
      <origin xyz="0 0 0.25" rpy="0 0 0"/>
      <geometry><cylinder radius="0.020000000000000004" length="0.5"/></geometry>
      <material name="leg6_shank_mat0"><color rgba="0.75 0.77000000000000002 0.80000000000000004 1"/></material>
    </visual>
    <visual name="leg6_shank_visual1">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><sphere radius="0.029999999999999999"/></geometry>
      <material name="leg6_shank_mat1"><color rgba="0.94999999999999996 0.55000000000000004 0.10000000000000001 1"/></material>
    </visual>
  </link>
  <link name="leg6_cross">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.14999999999999999"/>
      <inertia ixx="0.00014999999999999999" ixy="0" ixz="0" iyy="0.00014999999999999999" iyz="0" izz="0.00014999999999999999"/>
    </inertial>
    <visual name="leg6_cross_visual0">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><sphere radius="0.029999999999999999"/></geometry>
      <material name="leg6_cross_mat0"><color rgba="0.25 0.29999999999999999 0.34999999999999998 1"/></material>
    </visual>
  </link>
  <link name="leg6_tip">
  </link>
  <joint name="leg6_s1" type="revolute">
    <parent link="leg6_base"/>
    <child link="leg6_ball1"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.90000000000000002" upper="0.90000000000000002" effort="0" velocity="0"/>
  </joint>
  <joint name="leg6_s2" type="revolute">
    <parent link="leg6_ball1"/>
    <child link="leg6_ball2"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.90000000000000002" upper="0.90000000000000002" effort="0" velocity="0"/>
  </joint>
  <joint name="leg6_s3" type="revolute">
    <parent link="leg6_ball2"/>
    <child link="leg6_thigh"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.90000000000000002" upper="0.90000000000000002" effort="0" velocity="0"/>
  </joint>
  <joint name="leg6_knee" type="revolute">
    <parent link="leg6_thigh"/>
    <child link="leg6_shank"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.10000000000000001" upper="2.7999999999999998" effort="120" velocity="3"/>
    <dynamics damping="0.5"/>
  </joint>
  <joint name="leg6_u1" type="revolute">
    <parent link="leg6_shank"/>
    <child link="leg6_cross"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.90000000000000002" upper="0.90000000000000002" effort="0" velocity="0"/>
  </joint>
  <joint name="leg6_u2" type="revolute">
    <parent link="leg6_cross"/>
    <child link="leg6_tip"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.90000000000000002" upper="0.90000000000000002" effort="0" velocity="0"/>
  </joint>
</robot>
