<?xml version="1.0"?>
<!-- A 7-joint serial arm for the `gimbal dynamics` CLI tests (tests/cli): mixed axes (one
     oblique), rotated joint origins and inertial frames, friction on every joint, a fixed
     tool link with an offset and a rotation. Every inertia is positive definite and meets
     the triangle inequality. -->
<robot name="chain7">
  <link name="base">
    <inertial><origin xyz="0 0 0.02" rpy="0 0 0"/><mass value="3.0"/>
      <inertia ixx="0.02" iyy="0.02" izz="0.03" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="j1" type="continuous">
    <parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit effort="50" velocity="4"/><dynamics damping="0.05" friction="0.02"/>
  </joint>
  <link name="link1">
    <inertial><origin xyz="0.01 0 0.04" rpy="0 0 0"/><mass value="2.1"/>
      <inertia ixx="0.011" iyy="0.012" izz="0.008" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="j2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0.12" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="50" velocity="4"/><dynamics damping="0.04" friction="0.015"/>
  </joint>
  <link name="link2">
    <inertial><origin xyz="0 0.005 0.1" rpy="0.1 0 0"/><mass value="1.7"/>
      <inertia ixx="0.009" iyy="0.0085" izz="0.004" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="j3" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0.02 0 0.25" rpy="0 0 0.3"/><axis xyz="1 0 0"/>
    <limit lower="-2.5" upper="2.5" effort="50" velocity="4"/><dynamics damping="0.03" friction="0.01"/>
  </joint>
  <link name="link3">
    <inertial><origin xyz="0.07 -0.01 0.02" rpy="0 0.2 0.05"/><mass value="1.3"/>
      <inertia ixx="0.004" iyy="0.006" izz="0.005" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="j4" type="revolute">
    <parent link="link3"/><child link="link4"/>
    <origin xyz="0.15 0.01 0" rpy="0 -0.2 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.5" upper="2.5" effort="50" velocity="4"/><dynamics damping="0.02" friction="0.008"/>
  </joint>
  <link name="link4">
    <inertial><origin xyz="0.01 0.02 0.09" rpy="0 0 0"/><mass value="0.9"/>
      <inertia ixx="0.003" iyy="0.0026" izz="0.0012" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="j5" type="continuous">
    <parent link="link4"/><child link="link5"/>
    <origin xyz="0 0 0.2" rpy="0.1 0 0"/><axis xyz="0 0 1"/>
    <limit effort="50" velocity="4"/><dynamics damping="0.01" friction="0.005"/>
  </joint>
  <link name="link5">
    <inertial><origin xyz="0.005 0 0.04" rpy="0.3 -0.1 0"/><mass value="0.6"/>
      <inertia ixx="0.0011" iyy="0.0012" izz="0.0007" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="j6" type="revolute">
    <parent link="link5"/><child link="link6"/>
    <origin xyz="0.04 0.02 0.1" rpy="0 0 -0.4"/><axis xyz="0.6 0 0.8"/>
    <limit lower="-2.5" upper="2.5" effort="50" velocity="4"/><dynamics damping="0.008" friction="0.003"/>
  </joint>
  <link name="link6">
    <inertial><origin xyz="0.02 0.01 0.03" rpy="0 0 0.25"/><mass value="0.4"/>
      <inertia ixx="0.0006" iyy="0.0005" izz="0.0004" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="j7" type="continuous">
    <parent link="link6"/><child link="link7"/>
    <origin xyz="0 0 0.08" rpy="0.2 0.1 0"/><axis xyz="0 -1 0"/>
    <limit effort="50" velocity="4"/><dynamics damping="0.005" friction="0.002"/>
  </joint>
  <link name="link7">
    <inertial><origin xyz="0 0.003 0.02" rpy="0.05 0.05 0.05"/><mass value="0.25"/>
      <inertia ixx="0.00021" iyy="0.00018" izz="0.0002" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="link7"/><child link="tool"/>
    <origin xyz="0.01 0 0.06" rpy="0 1.5707963267948966 0"/>
  </joint>
  <link name="tool"/>
</robot>
