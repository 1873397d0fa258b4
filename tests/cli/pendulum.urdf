<?xml version="1.0"?>
<!-- A pendulum for the `gimbal dynamics` CLI tests (tests/cli/test_cli_dynamics.cpp, whose
     hand calculations use these numbers):
       base   0.5 kg at the root origin
       j1     revolute about +y, 0.05 m below the root origin; damping 0.05, friction 0.02
       arm    m = 0.8 kg, COM l = 0.3 m below the joint, Iyy = 0.0025 kg m^2 about the COM
       tool   0.02 m forward and 0.4 m below the joint, yawed by +90 deg about z -->
<robot name="pendulum">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="j1" type="revolute">
    <parent link="base"/>
    <child link="arm"/>
    <origin xyz="0 0 -0.05" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="20"/>
    <dynamics damping="0.05" friction="0.02"/>
  </joint>
  <link name="arm">
    <inertial>
      <origin xyz="0 0 -0.3" rpy="0 0 0"/>
      <mass value="0.8"/>
      <inertia ixx="0.002" iyy="0.0025" izz="0.001" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="arm"/>
    <child link="tool"/>
    <origin xyz="0.02 0 -0.4" rpy="0 0 1.5707963267948966"/>
  </joint>
  <link name="tool"/>
</robot>
