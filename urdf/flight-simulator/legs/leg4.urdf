<?xml version="1.0"?>
<robot name="leg4">
  <link name="leg4_base">
    <visual name="leg4_base_visual0">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><cylinder radius="0.12" length="0.040000000000000001"/></geometry>
      <material name="leg4_base_mat0"><color rgba="0.55000000000000004 0.56999999999999995 0.59999999999999998 1"/></material>
    </visual>
  </link>
  <link name="leg4_cross">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.014999999999999999"/>
    </inertial>
    <visual name="leg4_cross_visual0">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><sphere radius="0.071999999999999995"/></geometry>
      <material name="leg4_cross_mat0"><color rgba="0.25 0.29999999999999999 0.34999999999999998 1"/></material>
    </visual>
  </link>
  <link name="leg4_cylinder">
    <inertial>
      <origin xyz="0 0 0.5" rpy="0 0 0"/>
      <mass value="55"/>
      <inertia ixx="5" ixy="0" ixz="0" iyy="5" iyz="0" izz="0.14999999999999999"/>
    </inertial>
    <visual name="leg4_cylinder_visual0">
      <origin xyz="0 0 0.62000000000000011" rpy="0 0 0"/>
      <geometry><cylinder radius="0.059999999999999998" length="1.2400000000000002"/></geometry>
      <material name="leg4_cylinder_mat0"><color rgba="0.55000000000000004 0.56999999999999995 0.59999999999999998 1"/></material>
    </visual>
  </link>
  <link name="leg4_rod">
    <inertial>
      <origin xyz="0 0 -0.45000000000000001" rpy="0 0 0"/>
      <mass value="20"/>
      <inertia ixx="1.3999999999999999" ixy="0" ixz="0" iyy="1.3999999999999999" iyz="0" izz="0.02"/>
    </inertial>
    <visual name="leg4_rod_visual0">
      <origin xyz="0 0 -0.62000000000000011" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035999999999999997" length="1.2400000000000002"/></geometry>
      <material name="leg4_rod_mat0"><color rgba="0.75 0.77000000000000002 0.80000000000000004 1"/></material>
    </visual>
  </link>
  <link name="leg4_ball1">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/>
    </inertial>
    <visual name="leg4_ball1_visual0">
      <origin xyz="0 0 0" rpy="0 -0 0"/>
      <geometry><sphere radius="0.059999999999999998"/></geometry>
      <material name="leg4_ball1_mat0"><color rgba="0.25 0.29999999999999999 0.34999999999999998 1"/></material>
    </visual>
  </link>
  <link name="leg4_ball2">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/>
    </inertial>
  </link>
  <link name="leg4_tip">
  </link>
  <joint name="leg4_u1" type="revolute">
    <parent link="leg4_base"/>
    <child link="leg4_cross"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.69999999999999996" upper="0.69999999999999996" effort="0" velocity="0"/>
  </joint>
  <joint name="leg4_u2" type="revolute">
    <parent link="leg4_cross"/>
    <child link="leg4_cylinder"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.69999999999999996" upper="0.69999999999999996" effort="0" velocity="0"/>
  </joint>
  <joint name="leg4_slide" type="prismatic">
    <parent link="leg4_cylinder"/>
    <child link="leg4_rod"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="1.55" upper="2.3500000000000001" effort="30000" velocity="0.80000000000000004"/>
    <dynamics damping="200"/>
  </joint>
  <joint name="leg4_s1" type="revolute">
    <parent link="leg4_rod"/>
    <child link="leg4_ball1"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.80000000000000004" upper="0.80000000000000004" effort="0" velocity="0"/>
  </joint>
  <joint name="leg4_s2" type="revolute">
    <parent link="leg4_ball1"/>
    <child link="leg4_ball2"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.80000000000000004" upper="0.80000000000000004" effort="0" velocity="0"/>
  </joint>
  <joint name="leg4_s3" type="revolute">
    <parent link="leg4_ball2"/>
    <child link="leg4_tip"/>
    <origin xyz="0 0 0" rpy="0 -0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.80000000000000004" upper="0.80000000000000004" effort="0" velocity="0"/>
  </joint>
</robot>
