<robot name="two-arms">
  <link name="world" />
  <link name="left_base_link">
    <inertial>
      <mass value="4.0" />
      <origin rpy="0 0 0" xyz="0.0 0.0 0.0" />
      <inertia ixx="0.00443333156" ixy="0.0" ixz="0.0" iyy="0.00443333156" iyz="0.0" izz="0.0072" />
    </inertial>
  </link>
  <joint name="left_shoulder_pan_joint" type="revolute">
    <parent link="left_base_link" />
    <child link="left_shoulder_link" />
    <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.089159" />
    <axis xyz="0 0 1" />
    <limit effort="150.0" lower="-6.28318530718" upper="6.28318530718" velocity="3.15" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  <link name="left_shoulder_link">
    <inertial>
      <mass value="3.7" />
      <origin rpy="0 0 0" xyz="0.0 0.0 0.0" />
      <inertia ixx="0.010267495893" ixy="0.0" ixz="0.0" iyy="0.010267495893" iyz="0.0" izz="0.00666" />
    </inertial>
  </link>
  <joint name="left_shoulder_lift_joint" type="revolute">
    <parent link="left_shoulder_link" />
    <child link="left_upper_arm_link" />
    <origin rpy="0.0 1.57079632679 0.0" xyz="0.0 0.13585 0.0" />
    <axis xyz="0 1 0" />
    <limit effort="150.0" lower="-6.28318530718" upper="6.28318530718" velocity="3.15" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  <link name="left_upper_arm_link">
    <inertial>
      <mass value="8.393" />
      <origin rpy="0 0 0" xyz="0.0 0.0 0.28" />
      <inertia ixx="0.22689067591" ixy="0.0" ixz="0.0" iyy="0.22689067591" iyz="0.0" izz="0.0151074" />
    </inertial>
  </link>
  <joint name="left_elbow_joint" type="revolute">
    <parent link="left_upper_arm_link" />
    <child link="left_forearm_link" />
    <origin rpy="0.0 0.0 0.0" xyz="0.0 -0.1197 0.425" />
    <axis xyz="0 1 0" />
    <limit effort="150.0" lower="-3.14159265359" upper="3.14159265359" velocity="3.15" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  <link name="left_forearm_link">
    <inertial>
      <mass value="2.275" />
      <origin rpy="0 0 0" xyz="0.0 0.0 0.25" />
      <inertia ixx="0.049443313556" ixy="0.0" ixz="0.0" iyy="0.049443313556" iyz="0.0" izz="0.004095" />
    </inertial>
  </link>
  <joint name="left_wrist_1_joint" type="revolute">
    <parent link="left_forearm_link" />
    <child link="left_wrist_1_link" />
    <origin rpy="0.0 1.57079632679 0.0" xyz="0.0 0.0 0.39225" />
    <axis xyz="0 1 0" />
    <limit effort="28.0" lower="-6.28318530718" upper="6.28318530718" velocity="3.2" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  <link name="left_wrist_1_link">
    <inertial>
      <mass value="1.219" />
      <origin rpy="0 0 0" xyz="0.0 0.0 0.0" />
      <inertia ixx="0.111172755531" ixy="0.0" ixz="0.0" iyy="0.111172755531" iyz="0.0" izz="0.21942" />
    </inertial>
  </link>
  <joint name="left_wrist_2_joint" type="revolute">
    <parent link="left_wrist_1_link" />
    <child link="left_wrist_2_link" />
    <origin rpy="0.0 0.0 0.0" xyz="0.0 0.093 0.0" />
    <axis xyz="0 0 1" />
    <limit effort="28.0" lower="-6.28318530718" upper="6.28318530718" velocity="3.2" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  <link name="left_wrist_2_link">
    <inertial>
      <mass value="1.219" />
      <origin rpy="0 0 0" xyz="0.0 0.0 0.0" />
      <inertia ixx="0.111172755531" ixy="0.0" ixz="0.0" iyy="0.111172755531" iyz="0.0" izz="0.21942" />
    </inertial>
  </link>
  <joint name="left_wrist_3_joint" type="revolute">
    <parent link="left_wrist_2_link" />
    <child link="left_wrist_3_link" />
    <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.09465" />
    <axis xyz="0 1 0" />
    <limit effort="28.0" lower="-6.28318530718" upper="6.28318530718" velocity="3.2" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  <link name="left_wrist_3_link">
    <inertial>
      <mass value="0.1879" />
      <origin rpy="0 0 0" xyz="0.0 0.0 0.0" />
      <inertia ixx="0.0171364731454" ixy="0.0" ixz="0.0" iyy="0.0171364731454" iyz="0.0" izz="0.033822" />
    </inertial>
  </link>
  <joint name="left_ee_fixed_joint" type="fixed">
    <parent link="left_wrist_3_link" />
    <child link="left_ee_link" />
    <origin rpy="0.0 0.0 1.57079632679" xyz="0.0 0.0823 0.0" />
  </joint>
  <link name="left_ee_link">
    <inertial>
      <mass value="0" />
      <origin rpy="0 0 0" xyz="0 0 0" />
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0" />
    </inertial>
  </link>
  <link name="left_base">
    <inertial>
      <mass value="0" />
      <origin rpy="0 0 0" xyz="0 0 0" />
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0" />
    </inertial>
  </link>
  <joint name="left_base_link-base_fixed_joint" type="fixed">
    <origin rpy="0 0 -3.14159265359" xyz="0 0 0" />
    <parent link="left_base_link" />
    <child link="left_base" />
  </joint>
  <link name="left_tool0">
    <inertial>
      <mass value="0" />
      <origin rpy="0 0 0" xyz="0 0 0" />
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0" />
    </inertial>
  </link>
  <joint name="left_wrist_3_link-tool0_fixed_joint" type="fixed">
    <origin rpy="-1.57079632679 0 0" xyz="0 0.0823 0" />
    <parent link="left_wrist_3_link" />
    <child link="left_tool0" />
  </joint>
  <joint name="left_mount" type="fixed">
    <parent link="world" />
    <child link="left_base_link" />
    <origin xyz="0.0 0.42 0.0" rpy="0 0 0" />
  </joint>
  <link name="right_base_link">
    <inertial>
      <mass value="4.0" />
      <origin rpy="0 0 0" xyz="0.0 0.0 0.0" />
      <inertia ixx="0.00443333156" ixy="0.0" ixz="0.0" iyy="0.00443333156" iyz="0.0" izz="0.0072" />
    </inertial>
  </link>
  <joint name="right_shoulder_pan_joint" type="revolute">
    <parent link="right_base_link" />
    <child link="right_shoulder_link" />
    <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.089159" />
    <axis xyz="0 0 1" />
    <limit effort="150.0" lower="-6.28318530718" upper="6.28318530718" velocity="3.15" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  <link name="right_shoulder_link">
    <inertial>
      <mass value="3.7" />
      <origin rpy="0 0 0" xyz="0.0 0.0 0.0" />
      <inertia ixx="0.010267495893" ixy="0.0" ixz="0.0" iyy="0.010267495893" iyz="0.0" izz="0.00666" />
    </inertial>
  </link>
  <joint name="right_shoulder_lift_joint" type="revolute">
    <parent link="right_shoulder_link" />
    <child link="right_upper_arm_link" />
    <origin rpy="0.0 1.57079632679 0.0" xyz="0.0 0.13585 0.0" />
    <axis xyz="0 1 0" />
    <limit effort="150.0" lower="-6.28318530718" upper="6.28318530718" velocity="3.15" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  <link name="right_upper_arm_link">
    <inertial>
      <mass value="8.393" />
      <origin rpy="0 0 0" xyz="0.0 0.0 0.28" />
      <inertia ixx="0.22689067591" ixy="0.0" ixz="0.0" iyy="0.22689067591" iyz="0.0" izz="0.0151074" />
    </inertial>
  </link>
  <joint name="right_elbow_joint" type="revolute">
    <parent link="right_upper_arm_link" />
    <child link="right_forearm_link" />
    <origin rpy="0.0 0.0 0.0" xyz="0.0 -0.1197 0.425" />
    <axis xyz="0 1 0" />
    <limit effort="150.0" lower="-3.14159265359" upper="3.14159265359" velocity="3.15" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  <link name="right_forearm_link">
    <inertial>
      <mass value="2.275" />
      <origin rpy="0 0 0" xyz="0.0 0.0 0.25" />
      <inertia ixx="0.049443313556" ixy="0.0" ixz="0.0" iyy="0.049443313556" iyz="0.0" izz="0.004095" />
    </inertial>
  </link>
  <joint name="right_wrist_1_joint" type="revolute">
    <parent link="right_forearm_link" />
    <child link="right_wrist_1_link" />
    <origin rpy="0.0 1.57079632679 0.0" xyz="0.0 0.0 0.39225" />
    <axis xyz="0 1 0" />
    <limit effort="28.0" lower="-6.28318530718" upper="6.28318530718" velocity="3.2" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  <link name="right_wrist_1_link">
    <inertial>
      <mass value="1.219" />
      <origin rpy="0 0 0" xyz="0.0 0.0 0.0" />
      <inertia ixx="0.111172755531" ixy="0.0" ixz="0.0" iyy="0.111172755531" iyz="0.0" izz="0.21942" />
    </inertial>
  </link>
  <joint name="right_wrist_2_joint" type="revolute">
    <parent link="right_wrist_1_link" />
    <child link="right_wrist_2_link" />
    <origin rpy="0.0 0.0 0.0" xyz="0.0 0.093 0.0" />
    <axis xyz="0 0 1" />
    <limit effort="28.0" lower="-6.28318530718" upper="6.28318530718" velocity="3.2" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  <link name="right_wrist_2_link">
    <inertial>
      <mass value="1.219" />
      <origin rpy="0 0 0" xyz="0.0 0.0 0.0" />
      <inertia ixx="0.111172755531" ixy="0.0" ixz="0.0" iyy="0.111172755531" iyz="0.0" izz="0.21942" />
    </inertial>
  </link>
  <joint name="right_wrist_3_joint" type="revolute">
    <parent link="right_wrist_2_link" />
    <child link="right_wrist_3_link" />
    <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.09465" />
    <axis xyz="0 1 0" />
    <limit effort="28.0" lower="-6.28318530718" upper="6.28318530718" velocity="3.2" />
    <dynamics damping="0.0" friction="0.0" />
  </joint>
  <link name="right_wrist_3_link">
    <inertial>
      <mass value="0.1879" />
      <origin rpy="0 0 0" xyz="0.0 0.0 0.0" />
      <inertia ixx="0.0171364731454" ixy="0.0" ixz="0.0" iyy="0.0171364731454" iyz="0.0" izz="0.033822" />
    </inertial>
  </link>
  <joint name="right_ee_fixed_joint" type="fixed">
    <parent link="right_wrist_3_link" />
    <child link="right_ee_link" />
    <origin rpy="0.0 0.0 1.57079632679" xyz="0.0 0.0823 0.0" />
  </joint>
  <link name="right_ee_link">
    <inertial>
      <mass value="0" />
      <origin rpy="0 0 0" xyz="0 0 0" />
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0" />
    </inertial>
  </link>
  <link name="right_base">
    <inertial>
      <mass value="0" />
      <origin rpy="0 0 0" xyz="0 0 0" />
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0" />
    </inertial>
  </link>
  <joint name="right_base_link-base_fixed_joint" type="fixed">
    <origin rpy="0 0 -3.14159265359" xyz="0 0 0" />
    <parent link="right_base_link" />
    <child link="right_base" />
  </joint>
  <link name="right_tool0">
    <inertial>
      <mass value="0" />
      <origin rpy="0 0 0" xyz="0 0 0" />
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0" />
    </inertial>
  </link>
  <joint name="right_wrist_3_link-tool0_fixed_joint" type="fixed">
    <origin rpy="-1.57079632679 0 0" xyz="0 0.0823 0" />
    <parent link="right_wrist_3_link" />
    <child link="right_tool0" />
  </joint>
  <joint name="right_mount" type="fixed">
    <parent link="world" />
    <child link="right_base_link" />
    <origin xyz="0.0 -0.42 0.0" rpy="0 0 0" />
  </joint>
  <link name="box">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0" />
      <mass value="1.5" />
      <inertia ixx="0.022500000000000003" ixy="0" ixz="0" iyy="0.022500000000000003" iyz="0" izz="0.022500000000000003" />
    </inertial>
  </link>
  <joint name="box_free" type="floating">
    <parent link="world" />
    <child link="box" />
  </joint>
  <link name="box_left_grasp" />
  <joint name="box_left_grasp_joint" type="fixed">
    <parent link="box" />
    <child link="box_left_grasp" />
    <origin xyz="0 0.15 0" rpy="1.5707963267948966 0 0" />
  </joint>
  <link name="box_right_grasp" />
  <joint name="box_right_grasp_joint" type="fixed">
    <parent link="box" />
    <child link="box_right_grasp" />
    <origin xyz="0 -0.15 0" rpy="-1.5707963267948966 0 0" />
  </joint>
</robot>
