<?xml version="1.0"?>
<!--
  6-joint arm with UR5 dimensions (kinematics as in ur_description's ur5, including its
  rpy = (0, pi/2, 0) joint frames) and UR5-like masses; COM offsets moved off the joint axes
  and a 0.35 kg tool on the flange, so no term of the dynamics vanishes by symmetry.
  Small viscous damping on every joint. Inertias are diagonal in the inertial frames; the
  wrist inertial frames carry an rpy.
-->
<robot name="arm6">
  <link name="base_link">
    <inertial>
      <origin xyz="0.0 0.0 0.03" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.00443333156" ixy="0" ixz="0" iyy="0.00443333156" iyz="0" izz="0.0072"/>
    </inertial>
  </link>

  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0.089159" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853071795862" upper="6.2831853071795862" effort="150.0" velocity="3.15"/>
    <dynamics damping="0.2"/>
  </joint>

  <link name="shoulder_link">
    <inertial>
      <origin xyz="0.0 -0.002 -0.012" rpy="0 0 0"/>
      <mass value="3.7"/>
      <inertia ixx="0.010267495893" ixy="0" ixz="0" iyy="0.010267495893" iyz="0" izz="0.00666"/>
    </inertial>
  </link>

  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0.13585 0" rpy="0 1.5707963267948966 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.2831853071795862" upper="6.2831853071795862" effort="150.0" velocity="3.15"/>
    <dynamics damping="0.2"/>
  </joint>

  <link name="upper_arm_link">
    <inertial>
      <origin xyz="0.004 -0.008 0.28" rpy="0 0 0"/>
      <mass value="8.393"/>
      <inertia ixx="0.22689067591" ixy="0" ixz="0" iyy="0.22689067591" iyz="0" izz="0.0151074"/>
    </inertial>
  </link>

  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="0 -0.1197 0.425" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.1415926535897931" upper="3.1415926535897931" effort="150.0" velocity="3.15"/>
    <dynamics damping="0.15"/>
  </joint>

  <link name="forearm_link">
    <inertial>
      <origin xyz="-0.003 0.005 0.25" rpy="0 0 0"/>
      <mass value="2.275"/>
      <inertia ixx="0.049443313556" ixy="0" ixz="0" iyy="0.049443313556" iyz="0" izz="0.004095"/>
    </inertial>
  </link>

  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="0 0 0.39225" rpy="0 1.5707963267948966 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.2831853071795862" upper="6.2831853071795862" effort="28.0" velocity="3.2"/>
    <dynamics damping="0.05"/>
  </joint>

  <link name="wrist_1_link">
    <inertial>
      <origin xyz="0.002 0.09 -0.004" rpy="0.1 0 0.2"/>
      <mass value="1.219"/>
      <inertia ixx="0.00255989897604" ixy="0" ixz="0" iyy="0.00255989897604" iyz="0" izz="0.0021942"/>
    </inertial>
  </link>

  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 0.093 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853071795862" upper="6.2831853071795862" effort="28.0" velocity="3.2"/>
    <dynamics damping="0.05"/>
  </joint>

  <link name="wrist_2_link">
    <inertial>
      <origin xyz="-0.003 0.002 0.09" rpy="0 -0.15 0.3"/>
      <mass value="1.219"/>
      <inertia ixx="0.00255989897604" ixy="0" ixz="0" iyy="0.00255989897604" iyz="0" izz="0.0021942"/>
    </inertial>
  </link>

  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0 0.09465" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-6.2831853071795862" upper="6.2831853071795862" effort="28.0" velocity="3.2"/>
    <dynamics damping="0.05"/>
  </joint>

  <link name="wrist_3_link">
    <inertial>
      <origin xyz="0.001 0.065 0.002" rpy="1.5707963267948966 0 0"/>
      <mass value="0.1879"/>
      <inertia ixx="0.000084" ixy="0" ixz="0" iyy="0.000084" iyz="0" izz="0.000132"/>
    </inertial>
  </link>

  <joint name="tool_joint" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="tool_link"/>
    <origin xyz="0 0.0823 0" rpy="0 0 1.5707963267948966"/>
  </joint>

  <link name="tool_link">
    <inertial>
      <origin xyz="0.05 0.004 -0.006" rpy="0 0 0"/>
      <mass value="0.35"/>
      <inertia ixx="0.00021" ixy="0" ixz="0" iyy="0.00042" iyz="0" izz="0.00038"/>
    </inertial>
  </link>
</robot>
