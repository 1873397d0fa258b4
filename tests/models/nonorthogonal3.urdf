<?xml version="1.0"?>
<!--
  Test chain with nothing lined up: three revolute joints with non-orthogonal unit axes
  (normalised (1,2,3), (-2,1,0.5), (0.3,-0.7,1.1), printed with 17 significant digits),
  joint origins with rpy, inertial frames with rpy AND full inertia tensors in them, a fixed
  tool link with its own rpy and inertial, and a base link with mass (for the free base).

  Each tensor is R diag(principal) R^T (positive definite, triangle inequality holds):
    base_link  principal (0.012, 0.018, 0.024)         R = rpy(0.4, -0.3, 0.9)
    link1      principal (0.004, 0.006, 0.0085)        R = rpy(0.7, 0.2, -0.6)
    link2      principal (0.0031, 0.0052, 0.0064)      R = rpy(-0.8, 0.5, 0.3)
    link3      principal (0.0011, 0.0016, 0.0023)      R = rpy(0.25, 1.1, -0.45)
    tool_link  principal (0.00031, 0.00042, 0.00058)   R = rpy(-0.3, -0.6, 1.2)
-->
<robot name="nonorthogonal3">
  <link name="base_link">
    <inertial>
      <origin xyz="0.02 -0.01 0.03" rpy="0.1 -0.2 0.3"/>
      <mass value="1.3"/>
      <inertia ixx="0.015994799095496851" ixy="-0.0030374833345839826" ixz="-0.00033576570998677903"
               iyy="0.015883605282832738" iyz="-0.0037305766997474295" izz="0.02212159562167041"/>
    </inertial>
  </link>

  <joint name="j1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0.05 0.02 0.1" rpy="0.3 -0.2 0.5"/>
    <axis xyz="0.2672612419124244 0.53452248382484879 0.80178372573727319"/>
    <limit lower="-3.0" upper="3.0" effort="20.0" velocity="6.0"/>
    <dynamics damping="0.05" friction="0.01"/>
  </joint>

  <link name="link1">
    <inertial>
      <origin xyz="0.03 0.04 -0.02" rpy="-0.5 0.25 1.1"/>
      <mass value="0.9"/>
      <inertia ixx="0.0048334315254957832" ixy="0.0012631891719668325" ixz="-0.00012525052240899013"
               iyy="0.0063407710789446757" iyz="-0.0013770593990273926" izz="0.0073257973955595437"/>
    </inertial>
  </link>

  <joint name="j2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.12 -0.03 0.04" rpy="-0.4 0.6 0.1"/>
    <axis xyz="-0.87287156094396956 0.43643578047198478 0.21821789023599239"/>
    <limit lower="-2.5" upper="2.5" effort="15.0" velocity="6.0"/>
    <dynamics damping="0.03"/>
  </joint>

  <link name="link2">
    <inertial>
      <origin xyz="-0.01 0.06 0.025" rpy="0.9 -0.35 -0.2"/>
      <mass value="0.7"/>
      <inertia ixx="0.003737692825880374" ixy="-0.00035583318140899889" ixz="0.00092266709283042516"
               iyy="0.005796391888656916" iyz="0.00083634593366914466" izz="0.0051659152854627117"/>
    </inertial>
  </link>

  <joint name="j3" type="continuous">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.02 0.09 -0.05" rpy="1.0 0.3 -0.7"/>
    <axis xyz="0.22423052782558076 -0.52320456492635514 0.82217860202712956"/>
    <limit effort="10.0" velocity="8.0"/>
    <dynamics damping="0.02" friction="0.005"/>
  </joint>

  <link name="link3">
    <inertial>
      <origin xyz="0.035 -0.015 0.045" rpy="-0.6 0.45 0.8"/>
      <mass value="0.45"/>
      <inertia ixx="0.0018307488539329952" ixy="-0.00024031102452994188" ixz="0.00038810227927663798"
               iyy="0.0018311673782470629" iyz="-0.00027200272202947449" izz="0.0013380837678199421"/>
    </inertial>
  </link>

  <joint name="tool_joint" type="fixed">
    <parent link="link3"/>
    <child link="tool_link"/>
    <origin xyz="0.04 0.01 0.07" rpy="0.2 -0.9 0.4"/>
  </joint>

  <link name="tool_link">
    <inertial>
      <origin xyz="0.015 0.02 -0.01" rpy="0.3 0.1 -0.5"/>
      <mass value="0.2"/>
      <inertia ixx="0.00044564109198773805" ixy="4.5060240133961441e-06" ixz="-7.7982051776385222e-05"
               iyy="0.00037995882633625898" iyz="-9.7695596088314998e-05" izz="0.00048440008167600294"/>
    </inertial>
  </link>
</robot>
