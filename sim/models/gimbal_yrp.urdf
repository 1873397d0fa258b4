<?xml version="1.0"?>
<!--
  3-axis camera gimbal, yaw -> roll -> pitch (the common "YRP" order of drone gimbals),
  hanging under the drone's mount plate.

  Frames (all URDF link frames, x forward, y left, z up when every joint is at zero):
    base_link    the mount plate bolted to the vehicle (with its dampers); the base {0}.
    yaw_arm      turns about z under the plate; an L-shaped arm that goes back and down to
                 the roll motor behind the camera.
    roll_arm     turns about x; goes forward and to the left side of the camera to the
                 pitch motor.
    pitch_link   the camera cradle, turns about y.
    camera_link  the camera body and its IMU (the tool {t}); fixed to the cradle.

  Mass properties are CAD-like: every inertial has a COM offset from the joint axes (real
  gimbals are never perfectly balanced) and a full inertia tensor about the COM, expressed
  in the inertial frame (principal moments rotated by a small angle, which is what CAD
  exports look like). Each tensor was built as R diag(principal) R^T and is positive
  definite and satisfies the triangle inequality:
    base_link   principal (3.1e-4, 3.6e-4, 6.2e-4)    rotated by rpy (0, 0, 0.12)
    yaw_arm     principal (1.05e-4, 1.4e-4, 6.8e-5)   rotated by rpy (0.05, -0.21, 0.08)
    roll_arm    principal (9.2e-5, 5.1e-5, 8.7e-5)    rotated by rpy (0.18, 0.04, -0.1)
    pitch_link  principal (2.2e-5, 1.9e-5, 3.1e-5)    rotated by rpy (0, 0.07, 0.03)
    camera_link principal (1.35e-4, 2.05e-4, 1.85e-4) rotated by rpy (0.02, 0.09, -0.05)
  Motor limits are those of small brushless gimbal motors (GM2804 class).
  Plain URDF: no meshes, no ROS packages; visuals are primitive shapes for viewers only.
-->
<robot name="gimbal_yrp">
  <material name="grey"><color rgba="0.5 0.5 0.5 1"/></material>
  <material name="black"><color rgba="0.1 0.1 0.1 1"/></material>

  <link name="base_link">
    <inertial>
      <origin xyz="0.0040 -0.0020 -0.0060" rpy="0 0 0"/>
      <mass value="0.30"/>
      <inertia ixx="0.00031071655062869926" ixy="-5.9425656606783709e-06" ixz="0"
               iyy="0.00035928344937130076" iyz="0" izz="0.00062"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.004" rpy="0 0 0"/>
      <geometry><box size="0.09 0.07 0.006"/></geometry>
      <material name="grey"/>
    </visual>
  </link>

  <joint name="yaw_joint" type="continuous">
    <parent link="base_link"/>
    <child link="yaw_arm"/>
    <origin xyz="0 0 -0.022" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="0.8" velocity="15.0"/>
    <dynamics damping="0.002" friction="0.004"/>
  </joint>

  <link name="yaw_arm">
    <inertial>
      <origin xyz="-0.0240 0.0010 -0.0310" rpy="0 0 0"/>
      <mass value="0.12"/>
      <inertia ixx="0.00010375191532970952" ixy="-3.6408357196570553e-06" ixz="7.2019874114248387e-06"
               iyy="0.00013946819549529195" iyz="4.1037155484411105e-06" izz="6.9779889174998588e-05"/>
    </inertial>
    <visual>
      <origin xyz="-0.0225 0 -0.006" rpy="0 0 0"/>
      <geometry><box size="0.055 0.020 0.006"/></geometry>
      <material name="black"/>
    </visual>
    <visual>
      <origin xyz="-0.047 0 -0.030" rpy="0 0 0"/>
      <geometry><box size="0.006 0.020 0.050"/></geometry>
      <material name="black"/>
    </visual>
  </link>

  <joint name="roll_joint" type="revolute">
    <parent link="yaw_arm"/>
    <child link="roll_arm"/>
    <origin xyz="-0.045 0 -0.055" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.78539816339744828" upper="0.78539816339744828" effort="0.6" velocity="15.0"/>
    <dynamics damping="0.0015" friction="0.003"/>
  </joint>

  <link name="roll_arm">
    <inertial>
      <origin xyz="0.0260 0.0210 -0.0060" rpy="0 0 0"/>
      <mass value="0.10"/>
      <inertia ixx="9.1542745621339423e-05" ixy="-4.2056410229105417e-06" ixz="-8.7719433470368917e-07"
               iyy="5.2601270631151e-05" iyz="-6.2796629771698471e-06" izz="8.5855983747509611e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.024 0.021 -0.006" rpy="0 0 0"/>
      <geometry><box size="0.050 0.045 0.006"/></geometry>
      <material name="black"/>
    </visual>
  </link>

  <joint name="pitch_joint" type="revolute">
    <parent link="roll_arm"/>
    <child link="pitch_link"/>
    <origin xyz="0.048 0.042 -0.012" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.78539816339744828" upper="2.0943951023931957" effort="0.4" velocity="15.0"/>
    <dynamics damping="0.001" friction="0.002"/>
  </joint>

  <link name="pitch_link">
    <inertial>
      <origin xyz="0.0020 -0.0180 -0.0030" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="2.2041289213616741e-05" ixy="9.1266057868792694e-08" ixz="6.2766146228438422e-07"
               iyy="1.9002738803426398e-05" iyz="1.8835494856056325e-08" izz="3.0955971982956867e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.020 0" rpy="0 0 0"/>
      <geometry><box size="0.030 0.040 0.004"/></geometry>
      <material name="black"/>
    </visual>
  </link>

  <joint name="camera_joint" type="fixed">
    <parent link="pitch_link"/>
    <child link="camera_link"/>
    <origin xyz="0.006 -0.042 0.002" rpy="0 0 0"/>
  </joint>

  <link name="camera_link">
    <inertial>
      <origin xyz="0.0110 0.0015 -0.0050" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="0.00013558138563811927" ixy="3.5093676088400856e-06" ixz="4.4907664018916358e-06"
               iyy="0.00020481458772540011" iyz="1.7404760677721673e-07" izz="0.00018460402663648064"/>
    </inertial>
    <visual>
      <origin xyz="0.010 0 -0.004" rpy="0 0 0"/>
      <geometry><box size="0.060 0.045 0.040"/></geometry>
      <material name="grey"/>
    </visual>
  </link>
</robot>
