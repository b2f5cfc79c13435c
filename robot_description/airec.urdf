<?xml version="1.0"?>
<robot name="airec">
  <material name="white"><color rgba="0.93 0.93 0.95 1"/></material>
  <material name="grey"><color rgba="0.62 0.64 0.68 1"/></material>
  <material name="dark"><color rgba="0.2 0.21 0.24 1"/></material>
  <material name="lens"><color rgba="0.05 0.05 0.07 1"/></material>
  <link name="world">
  </link>
  <joint name="world_joint" type="fixed">
    <parent link="world"/><child link="base_footprint"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="base_footprint">
  </link>
  <joint name="base_joint" type="fixed">
    <parent link="base_footprint"/><child link="base_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="base_link">
    <inertial><origin xyz="0 0 0.1625" rpy="0 0 0"/><mass value="58.1"/><inertia ixx="2.32315" ixy="0" ixz="0" iyy="2.32315" iyz="0" izz="3.96629"/></inertial>
    <visual><origin xyz="0 0 0.1625" rpy="0 0 0"/><geometry><box size="0.64 0.64 0.265"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0.1625" rpy="0 0 0"/><geometry><box size="0.64 0.64 0.265"/></geometry></collision>
    <visual><origin xyz="0.2015 0.2015 0.1016" rpy="1.570796327 0 -0.7853981634"/><geometry><cylinder radius="0.1" length="0.05"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.2015 0.2015 0.1016" rpy="1.570796327 0 -0.7853981634"/><geometry><cylinder radius="0.1" length="0.05"/></geometry></collision>
    <visual><origin xyz="0.2015 -0.2015 0.1016" rpy="1.570796327 0 -2.35619449"/><geometry><cylinder radius="0.1" length="0.05"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.2015 -0.2015 0.1016" rpy="1.570796327 0 -2.35619449"/><geometry><cylinder radius="0.1" length="0.05"/></geometry></collision>
    <visual><origin xyz="-0.2015 0.2015 0.1016" rpy="1.570796327 0 0.7853981634"/><geometry><cylinder radius="0.1" length="0.05"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="-0.2015 0.2015 0.1016" rpy="1.570796327 0 0.7853981634"/><geometry><cylinder radius="0.1" length="0.05"/></geometry></collision>
    <visual><origin xyz="-0.2015 -0.2015 0.1016" rpy="1.570796327 0 -3.926990817"/><geometry><cylinder radius="0.1" length="0.05"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="-0.2015 -0.2015 0.1016" rpy="1.570796327 0 -3.926990817"/><geometry><cylinder radius="0.1" length="0.05"/></geometry></collision>
  </link>
  <joint name="base/joint_tip" type="fixed">
    <parent link="base_link"/><child link="base/link_tip"/>
    <origin xyz="0 0 0.2951" rpy="0 0 0"/>
  </joint>
  <link name="base/link_tip">
  </link>
  <joint name="torso/joint_0" type="fixed">
    <parent link="base/link_tip"/><child link="torso/link_0"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="torso/link_0">
    <inertial><origin xyz="0.025 0 0.1049" rpy="0 0 0"/><mass value="11.3"/><inertia ixx="0.126278" ixy="0" ixz="0" iyy="0.126278" iyz="0" izz="0.1695"/></inertial>
    <visual><origin xyz="0.025 0 0.1049" rpy="0 0 0"/><geometry><box size="0.3 0.3 0.21"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.025 0 0.1049" rpy="0 0 0"/><geometry><box size="0.3 0.3 0.21"/></geometry></collision>
  </link>
  <joint name="torso/joint_1" type="revolute">
    <parent link="torso/link_0"/><child link="torso/link_1"/>
    <origin xyz="0.025 0 0.125" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.785398163" upper="0.785398163" velocity="0.872664626" effort="700"/>
  </joint>
  <link name="torso/link_1">
    <inertial><origin xyz="0.02 0 0.25" rpy="0 0 0"/><mass value="14.1"/><inertia ixx="0.573987" ixy="0" ixz="0" iyy="0.5499" iyz="0" izz="0.100228"/></inertial>
    <visual><origin xyz="0.02 0 0.25" rpy="0 0 0"/><geometry><box size="0.18 0.23 0.66"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0.02 0 0.25" rpy="0 0 0"/><geometry><box size="0.18 0.23 0.66"/></geometry></collision>
  </link>
  <joint name="torso/joint_2" type="revolute">
    <parent link="torso/link_1"/><child link="torso/link_2"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.872664626" upper="1.83259571" velocity="1.57079633" effort="700"/>
  </joint>
  <link name="torso/link_2">
    <inertial><origin xyz="0 0 0.026" rpy="0 0 0"/><mass value="9.8"/><inertia ixx="0.0602635" ixy="0" ixz="0" iyy="0.0602635" iyz="0" izz="0.0414736"/></inertial>
    <visual><origin xyz="0 0 0.026" rpy="0 0 0"/><geometry><cylinder radius="0.092" length="0.22"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0.026" rpy="0 0 0"/><geometry><cylinder radius="0.092" length="0.22"/></geometry></collision>
  </link>
  <joint name="torso/joint_3" type="revolute">
    <parent link="torso/link_2"/><child link="torso/link_3"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.74532925" upper="1.74532925" velocity="1.57079633" effort="700"/>
  </joint>
  <link name="torso/link_3">
    <inertial><origin xyz="-0.043 0 0.31" rpy="0 0 0"/><mass value="19.8"/><inertia ixx="0.527381" ixy="0" ixz="0" iyy="0.53328" iyz="0" izz="0.421781"/></inertial>
    <visual><origin xyz="-0.043 0 0.31" rpy="0 0 0"/><geometry><box size="0.36 0.355 0.44"/></geometry><material name="white"/></visual>
    <collision><origin xyz="-0.043 0 0.31" rpy="0 0 0"/><geometry><box size="0.36 0.355 0.44"/></geometry></collision>
  </link>
  <joint name="head/joint_1" type="revolute">
    <parent link="torso/link_3"/><child link="head/link_1"/>
    <origin xyz="0 0 0.545" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.57079633" upper="1.57079633" velocity="5.58505361" effort="8"/>
  </joint>
  <link name="head/link_1">
    <inertial><origin xyz="-0.01 0 -0.005" rpy="0 0 0"/><mass value="0.58"/><inertia ixx="0.000676908" ixy="0" ixz="0" iyy="0.000847042" iyz="0" izz="0.000758253"/></inertial>
    <visual><origin xyz="-0.01 0 -0.005" rpy="0 0 0"/><geometry><box size="0.098 0.078 0.089"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="-0.01 0 -0.005" rpy="0 0 0"/><geometry><box size="0.098 0.078 0.089"/></geometry></collision>
  </link>
  <joint name="head/joint_2" type="revolute">
    <parent link="head/link_1"/><child link="head/link_2"/>
    <origin xyz="-0.02 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.872664626" upper="0.872664626" velocity="4.71238898" effort="8"/>
  </joint>
  <link name="head/link_2">
    <inertial><origin xyz="0 0 0.02" rpy="0 0 0"/><mass value="0.44"/><inertia ixx="0.000825" ixy="0" ixz="0" iyy="0.000780597" iyz="0" izz="0.000549597"/></inertial>
    <visual><origin xyz="0 0 0.02" rpy="0 0 0"/><geometry><box size="0.083 0.09 0.12"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0.02" rpy="0 0 0"/><geometry><box size="0.083 0.09 0.12"/></geometry></collision>
  </link>
  <joint name="head/joint_3" type="revolute">
    <parent link="head/link_2"/><child link="head/link_3"/>
    <origin xyz="0 0 0.041" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.698131701" upper="0.698131701" velocity="3.83972435" effort="8"/>
  </joint>
  <link name="head/link_3">
    <inertial><origin xyz="0.0075 0 0.05" rpy="0 0 0"/><mass value="1.43"/><inertia ixx="0.0105641" ixy="0" ixz="0" iyy="0.00953929" iyz="0" izz="0.0110408"/></inertial>
    <visual><origin xyz="0.0075 0 0.05" rpy="0 0 0"/><geometry><box size="0.205 0.225 0.195"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0.0075 0 0.05" rpy="0 0 0"/><geometry><box size="0.205 0.225 0.195"/></geometry></collision>
  </link>
  <joint name="head/joint_tip" type="fixed">
    <parent link="head/link_3"/><child link="head/link_tip"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="head/link_tip">
  </link>
  <joint name="head/see3cam_right_joint" type="fixed">
    <parent link="head/link_tip"/><child link="head/see3cam_right"/>
    <origin xyz="0.12 -0.042 0.06" rpy="0 0 0"/>
  </joint>
  <link name="head/see3cam_right">
    <visual><origin xyz="0 0 0" rpy="0 1.570796327 0"/><geometry><cylinder radius="0.012" length="0.012"/></geometry><material name="lens"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 1.570796327 0"/><geometry><cylinder radius="0.012" length="0.012"/></geometry></collision>
  </link>
  <joint name="head/see3cam_right_optical_joint" type="fixed">
    <parent link="head/see3cam_right"/><child link="head/see3cam_right_optical"/>
    <origin xyz="0 0 0" rpy="-1.570796327 0 -1.570796327"/>
  </joint>
  <link name="head/see3cam_right_optical">
  </link>
  <joint name="head/see3cam_left_joint" type="fixed">
    <parent link="head/link_tip"/><child link="head/see3cam_left"/>
    <origin xyz="0.12 0.042 0.06" rpy="0 0 0"/>
  </joint>
  <link name="head/see3cam_left">
    <visual><origin xyz="0 0 0" rpy="0 1.570796327 0"/><geometry><cylinder radius="0.012" length="0.012"/></geometry><material name="lens"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 1.570796327 0"/><geometry><cylinder radius="0.012" length="0.012"/></geometry></collision>
  </link>
  <joint name="head/see3cam_left_optical_joint" type="fixed">
    <parent link="head/see3cam_left"/><child link="head/see3cam_left_optical"/>
    <origin xyz="0 0 0" rpy="-1.570796327 0 -1.570796327"/>
  </joint>
  <link name="head/see3cam_left_optical">
  </link>
  <joint name="left_arm/joint_1" type="revolute">
    <parent link="torso/link_3"/><child link="left_arm/link_1"/>
    <origin xyz="0 0.25 0.4" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.22173048" upper="4.1887902" velocity="2.61799388" effort="220"/>
  </joint>
  <link name="left_arm/link_1">
    <inertial><origin xyz="0 -0.023 -0.01" rpy="1.570796327 0 0"/><mass value="4.4"/><inertia ixx="0.0244391" ixy="0" ixz="0" iyy="0.0244391" iyz="0" izz="0.0133848"/></inertial>
    <visual><origin xyz="0 -0.023 -0.01" rpy="1.570796327 0 0"/><geometry><cylinder radius="0.078" length="0.22"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0 -0.023 -0.01" rpy="1.570796327 0 0"/><geometry><cylinder radius="0.078" length="0.22"/></geometry></collision>
  </link>
  <joint name="left_arm/joint_2" type="revolute">
    <parent link="left_arm/link_1"/><child link="left_arm/link_2"/>
    <origin xyz="0 0 -0.01" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-2.18166156" upper="0.34906585" velocity="2.61799388" effort="220"/>
  </joint>
  <link name="left_arm/link_2">
    <inertial><origin xyz="0 0.005 -0.027" rpy="0 0 0"/><mass value="4.97"/><inertia ixx="0.0334647" ixy="0" ixz="0" iyy="0.0366123" iyz="0" izz="0.0299857"/></inertial>
    <visual><origin xyz="0 0.005 -0.027" rpy="0 0 0"/><geometry><box size="0.2 0.18 0.22"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0.005 -0.027" rpy="0 0 0"/><geometry><box size="0.2 0.18 0.22"/></geometry></collision>
  </link>
  <joint name="left_arm/joint_3" type="revolute">
    <parent link="left_arm/link_2"/><child link="left_arm/link_3"/>
    <origin xyz="0 0.01 -0.335" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951" upper="2.0943951" velocity="3.31612558" effort="110"/>
  </joint>
  <link name="left_arm/link_3">
    <inertial><origin xyz="0.01 0 0.07" rpy="0 0 0"/><mass value="3.88"/><inertia ixx="0.0347027" ixy="0" ixz="0" iyy="0.0347027" iyz="0" izz="0.0112054"/></inertial>
    <visual><origin xyz="0.01 0 0.07" rpy="0 0 0"/><geometry><cylinder radius="0.076" length="0.3"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0.01 0 0.07" rpy="0 0 0"/><geometry><cylinder radius="0.076" length="0.3"/></geometry></collision>
  </link>
  <joint name="left_arm/joint_4" type="revolute">
    <parent link="left_arm/link_3"/><child link="left_arm/link_4"/>
    <origin xyz="0.02 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.174532925" upper="2.44346095" velocity="3.31612558" effort="110"/>
  </joint>
  <link name="left_arm/link_4">
    <inertial><origin xyz="-0.01 0 -0.064" rpy="0 0 0"/><mass value="3.17"/><inertia ixx="0.0249836" ixy="0" ixz="0" iyy="0.0249836" iyz="0" izz="0.0114516"/></inertial>
    <visual><origin xyz="-0.01 0 -0.064" rpy="0 0 0"/><geometry><cylinder radius="0.085" length="0.27"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="-0.01 0 -0.064" rpy="0 0 0"/><geometry><cylinder radius="0.085" length="0.27"/></geometry></collision>
  </link>
  <joint name="left_arm/joint_5" type="revolute">
    <parent link="left_arm/link_4"/><child link="left_arm/link_5"/>
    <origin xyz="-0.02 0 -0.345" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96705973" upper="2.96705973" velocity="4.01425728" effort="50"/>
  </joint>
  <link name="left_arm/link_5">
    <inertial><origin xyz="0.02 0 0.05" rpy="0 0 0"/><mass value="2.37"/><inertia ixx="0.013351" ixy="0" ixz="0" iyy="0.013351" iyz="0" izz="0.0058065"/></inertial>
    <visual><origin xyz="0.02 0 0.05" rpy="0 0 0"/><geometry><cylinder radius="0.07" length="0.23"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0.02 0 0.05" rpy="0 0 0"/><geometry><cylinder radius="0.07" length="0.23"/></geometry></collision>
  </link>
  <joint name="left_arm/joint_6" type="revolute">
    <parent link="left_arm/link_5"/><child link="left_arm/link_6"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-1.57079633" upper="1.57079633" velocity="4.01425728" effort="50"/>
  </joint>
  <link name="left_arm/link_6">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="1.61"/><inertia ixx="0.00297786" ixy="0" ixz="0" iyy="0.00297786" iyz="0" izz="0.00297786"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.068"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.068"/></geometry></collision>
  </link>
  <joint name="left_arm/joint_7" type="revolute">
    <parent link="left_arm/link_6"/><child link="left_arm/link_7"/>
    <origin xyz="-0.01 -0.0635 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.174532925" upper="1.57079633" velocity="4.01425728" effort="30"/>
  </joint>
  <link name="left_arm/link_7">
    <inertial><origin xyz="0 0.011 0" rpy="1.570796327 0 0"/><mass value="0.36"/><inertia ixx="0.00025956" ixy="0" ixz="0" iyy="0.00025956" iyz="0" izz="0.00039762"/></inertial>
    <visual><origin xyz="0 0.011 0" rpy="1.570796327 0 0"/><geometry><cylinder radius="0.047" length="0.045"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0.011 0" rpy="1.570796327 0 0"/><geometry><cylinder radius="0.047" length="0.045"/></geometry></collision>
  </link>
  <joint name="left_arm/joint_tip" type="fixed">
    <parent link="left_arm/link_7"/><child link="left_arm/link_tip"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="left_arm/link_tip">
  </link>
  <joint name="left_hand/base_joint" type="fixed">
    <parent link="left_arm/link_tip"/><child link="left_hand/base_link"/>
    <origin xyz="0 0.0155 0" rpy="0 0 0"/>
  </joint>
  <link name="left_hand/base_link">
    <inertial><origin xyz="0.01 0.032 -0.085" rpy="0 0 0"/><mass value="1.6"/><inertia ixx="0.0122069" ixy="0" ixz="0" iyy="0.013278" iyz="0" izz="0.00517133"/></inertial>
    <visual><origin xyz="0.01 0.032 -0.085" rpy="0 0 0"/><geometry><box size="0.153 0.124 0.276"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0.01 0.032 -0.085" rpy="0 0 0"/><geometry><box size="0.153 0.124 0.276"/></geometry></collision>
  </link>
  <joint name="left_hand/palm_joint" type="fixed">
    <parent link="left_hand/base_link"/><child link="left_hand/palm_link"/>
    <origin xyz="0 0 -0.18" rpy="0 0 0"/>
  </joint>
  <link name="left_hand/palm_link">
  </link>
  <joint name="left_hand_thumb/joint_1" type="revolute">
    <parent link="left_hand/base_link"/><child link="left_hand_thumb/link_1"/>
    <origin xyz="0.04 0.006 -0.102" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0" upper="1.32645023" velocity="1.30899694" effort="1.5"/>
  </joint>
  <link name="left_hand_thumb/link_1">
    <inertial><origin xyz="0.004278659918 -0.002587096695 0" rpy="0 1.570796327 -0.5438324563"/><mass value="0.03"/><inertia ixx="4.57e-06" ixy="0" ixz="0" iyy="4.57e-06" iyz="0" izz="8.64e-06"/></inertial>
    <visual><origin xyz="0.004278659918 -0.002587096695 0" rpy="0 1.570796327 -0.5438324563"/><geometry><cylinder radius="0.024" length="0.01"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.004278659918 -0.002587096695 0" rpy="0 1.570796327 -0.5438324563"/><geometry><cylinder radius="0.024" length="0.01"/></geometry></collision>
    <visual><origin xyz="0.008557319836 -0.005174193389 0" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.008557319836 -0.005174193389 0" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry></collision>
  </link>
  <joint name="left_hand_thumb/joint_2" type="revolute">
    <parent link="left_hand_thumb/link_1"/><child link="left_hand_thumb/link_2"/>
    <origin xyz="0.0086 -0.0052 0" rpy="0 0 0"/>
    <axis xyz="0.1780544039 0.6842090578 0.7072160875"/>
    <limit lower="0" upper="0.610865238" velocity="1.30899694" effort="1.5"/>
  </joint>
  <link name="left_hand_thumb/link_2">
    <inertial><origin xyz="0.01936039389 -0.00501748428 0" rpy="0 1.570796327 -0.2535832449"/><mass value="0.03"/><inertia ixx="8.32e-06" ixy="0" ixz="0" iyy="8.32e-06" iyz="0" izz="8.64e-06"/></inertial>
    <visual><origin xyz="0.01936039389 -0.00501748428 0" rpy="0 1.570796327 -0.2535832449"/><geometry><cylinder radius="0.024" length="0.04"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.01936039389 -0.00501748428 0" rpy="0 1.570796327 -0.2535832449"/><geometry><cylinder radius="0.024" length="0.04"/></geometry></collision>
    <visual><origin xyz="0.03872078778 -0.01003496856 0" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.03872078778 -0.01003496856 0" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry></collision>
  </link>
  <joint name="left_hand_thumb/joint_3" type="revolute">
    <parent link="left_hand_thumb/link_2"/><child link="left_hand_thumb/link_3"/>
    <origin xyz="0.0382 -0.0099 0" rpy="0 0 0"/>
    <axis xyz="0.1780544039 0.6842090578 -0.7072160875"/>
    <limit lower="0" upper="0.872664626" velocity="1.30899694" effort="1.5"/>
  </joint>
  <link name="left_hand_thumb/link_3">
    <inertial><origin xyz="0.02025103324 -0.005550283185 -0.0003000153073" rpy="0 1.585083256 -0.2675051813"/><mass value="0.03"/><inertia ixx="8.73e-06" ixy="0" ixz="0" iyy="8.73e-06" iyz="0" izz="8.64e-06"/></inertial>
    <visual><origin xyz="0.02025103324 -0.005550283185 -0.0003000153073" rpy="0 1.585083256 -0.2675051813"/><geometry><cylinder radius="0.024" length="0.042"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.02025103324 -0.005550283185 -0.0003000153073" rpy="0 1.585083256 -0.2675051813"/><geometry><cylinder radius="0.024" length="0.042"/></geometry></collision>
    <visual><origin xyz="0.04050206648 -0.01110056637 -0.0006000306146" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.04050206648 -0.01110056637 -0.0006000306146" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry></collision>
  </link>
  <joint name="left_hand_thumb/joint_4" type="revolute">
    <parent link="left_hand_thumb/link_3"/><child link="left_hand_thumb/link_4"/>
    <origin xyz="0.0405 -0.0111 -0.0006" rpy="0 0 0"/>
    <axis xyz="0.1780544039 0.6842090578 -0.7072160875"/>
    <limit lower="0" upper="0.872664626" velocity="1.30899694" effort="1.5"/>
    <mimic joint="left_hand_thumb/joint_3" multiplier="1" offset="0"/>
  </joint>
  <link name="left_hand_thumb/link_4">
    <inertial><origin xyz="0.01357845249 -0.009415247719 -0.005764437379" rpy="0 1.906460577 -0.6062801379"/><mass value="0.03"/><inertia ixx="7.3825e-06" ixy="0" ixz="0" iyy="7.3825e-06" iyz="0" izz="8.64e-06"/></inertial>
    <visual><origin xyz="0.01357845249 -0.009415247719 -0.005764437379" rpy="0 1.906460577 -0.6062801379"/><geometry><cylinder radius="0.024" length="0.035"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.01357845249 -0.009415247719 -0.005764437379" rpy="0 1.906460577 -0.6062801379"/><geometry><cylinder radius="0.024" length="0.035"/></geometry></collision>
    <visual><origin xyz="0.02715690499 -0.01883049544 -0.01152887476" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.02715690499 -0.01883049544 -0.01152887476" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry></collision>
  </link>
  <joint name="left_hand_thumb/joint_tip_fsr_gpai_port" type="fixed">
    <parent link="left_hand_thumb/link_4"/><child link="left_hand_thumb/link_tip_fsr_gpai_port"/>
    <origin xyz="0.0212 -0.0147 -0.009" rpy="0 0 0"/>
  </joint>
  <link name="left_hand_thumb/link_tip_fsr_gpai_port">
  </link>
  <joint name="left_hand_first_finger/joint_1" type="revolute">
    <parent link="left_hand/base_link"/><child link="left_hand_first_finger/link_1"/>
    <origin xyz="0.0475 0 -0.1674" rpy="0 0 0"/>
    <axis xyz="-0.9902867295 0 -0.139040258"/>
    <limit lower="0" upper="1.57079633" velocity="1.30899694" effort="1.5"/>
  </joint>
  <link name="left_hand_first_finger/link_1">
    <inertial><origin xyz="0.003343194298 0.001746444783 -0.02370175062" rpy="0 2.983777054 0.4813972241"/><mass value="0.03"/><inertia ixx="1.008e-05" ixy="0" ixz="0" iyy="1.008e-05" iyz="0" izz="8.64e-06"/></inertial>
    <visual><origin xyz="0.003343194298 0.001746444783 -0.02370175062" rpy="0 2.983777054 0.4813972241"/><geometry><cylinder radius="0.024" length="0.048"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.003343194298 0.001746444783 -0.02370175062" rpy="0 2.983777054 0.4813972241"/><geometry><cylinder radius="0.024" length="0.048"/></geometry></collision>
    <visual><origin xyz="0.006686388596 0.003492889565 -0.04740350124" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.006686388596 0.003492889565 -0.04740350124" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry></collision>
  </link>
  <joint name="left_hand_first_finger/joint_2" type="revolute">
    <parent link="left_hand_first_finger/link_1"/><child link="left_hand_first_finger/link_2"/>
    <origin xyz="0.0067 0.0035 -0.0475" rpy="0 0 0"/>
    <axis xyz="-0.9902867295 0 -0.139040258"/>
    <limit lower="0" upper="1.57079633" velocity="1.30899694" effort="1.5"/>
    <mimic joint="left_hand_first_finger/joint_1" multiplier="1" offset="0"/>
  </joint>
  <link name="left_hand_first_finger/link_2">
    <inertial><origin xyz="0.004178992873 0.002183055978 -0.02962718828" rpy="0 2.983777054 0.4813972241"/><mass value="0.03"/><inertia ixx="1.29675e-05" ixy="0" ixz="0" iyy="1.29675e-05" iyz="0" izz="7.935e-06"/></inertial>
    <visual><origin xyz="0.004178992873 0.002183055978 -0.02962718828" rpy="0 2.983777054 0.4813972241"/><geometry><cylinder radius="0.023" length="0.06"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0.004178992873 0.002183055978 -0.02962718828" rpy="0 2.983777054 0.4813972241"/><geometry><cylinder radius="0.023" length="0.06"/></geometry></collision>
    <visual><origin xyz="0.008357985745 0.004366111957 -0.05925437655" rpy="0 0 0"/><geometry><sphere radius="0.023"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0.008357985745 0.004366111957 -0.05925437655" rpy="0 0 0"/><geometry><sphere radius="0.023"/></geometry></collision>
  </link>
  <joint name="left_hand_first_finger/joint_tip_fsr_gpai_port" type="fixed">
    <parent link="left_hand_first_finger/link_2"/><child link="left_hand_first_finger/link_tip_fsr_gpai_port"/>
    <origin xyz="0.007661486933 0.004002269293 -0.05431651184" rpy="0 0 0"/>
  </joint>
  <link name="left_hand_first_finger/link_tip_fsr_gpai_port">
  </link>
  <joint name="left_hand_second_finger/joint_1" type="revolute">
    <parent link="left_hand/base_link"/><child link="left_hand_second_finger/link_1"/>
    <origin xyz="0.01 0 -0.18" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="0" upper="1.57079633" velocity="1.30899694" effort="1.5"/>
  </joint>
  <link name="left_hand_second_finger/link_1">
    <inertial><origin xyz="0 0.001745366234 -0.02393645121" rpy="0 3.068804805 1.570796327"/><mass value="0.03"/><inertia ixx="1.008e-05" ixy="0" ixz="0" iyy="1.008e-05" iyz="0" izz="8.64e-06"/></inertial>
    <visual><origin xyz="0 0.001745366234 -0.02393645121" rpy="0 3.068804805 1.570796327"/><geometry><cylinder radius="0.024" length="0.048"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0.001745366234 -0.02393645121" rpy="0 3.068804805 1.570796327"/><geometry><cylinder radius="0.024" length="0.048"/></geometry></collision>
    <visual><origin xyz="0 0.003490732469 -0.04787290243" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0.003490732469 -0.04787290243" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry></collision>
  </link>
  <joint name="left_hand_second_finger/joint_2" type="revolute">
    <parent link="left_hand_second_finger/link_1"/><child link="left_hand_second_finger/link_2"/>
    <origin xyz="0 0.0035 -0.048" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="0" upper="1.57079633" velocity="1.30899694" effort="1.5"/>
    <mimic joint="left_hand_second_finger/joint_1" multiplier="1" offset="0"/>
  </joint>
  <link name="left_hand_second_finger/link_2">
    <inertial><origin xyz="0 0.002181707793 -0.02992056402" rpy="0 3.068804805 1.570796327"/><mass value="0.03"/><inertia ixx="1.29675e-05" ixy="0" ixz="0" iyy="1.29675e-05" iyz="0" izz="7.935e-06"/></inertial>
    <visual><origin xyz="0 0.002181707793 -0.02992056402" rpy="0 3.068804805 1.570796327"/><geometry><cylinder radius="0.023" length="0.06"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0.002181707793 -0.02992056402" rpy="0 3.068804805 1.570796327"/><geometry><cylinder radius="0.023" length="0.06"/></geometry></collision>
    <visual><origin xyz="0 0.004363415586 -0.05984112803" rpy="0 0 0"/><geometry><sphere radius="0.023"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0.004363415586 -0.05984112803" rpy="0 0 0"/><geometry><sphere radius="0.023"/></geometry></collision>
  </link>
  <joint name="left_hand_second_finger/joint_tip_fsr_gpai_port" type="fixed">
    <parent link="left_hand_second_finger/link_2"/><child link="left_hand_second_finger/link_tip_fsr_gpai_port"/>
    <origin xyz="0 0.00399979762 -0.05485436736" rpy="0 0 0"/>
  </joint>
  <link name="left_hand_second_finger/link_tip_fsr_gpai_port">
  </link>
  <joint name="left_hand_third_finger/joint_1" type="revolute">
    <parent link="left_hand/base_link"/><child link="left_hand_third_finger/link_1"/>
    <origin xyz="-0.0275 0 -0.1674" rpy="0 0 0"/>
    <axis xyz="-0.9902867295 0 0.139040258"/>
    <limit lower="0" upper="1.57079633" velocity="1.30899694" effort="1.5"/>
  </joint>
  <link name="left_hand_third_finger/link_1">
    <inertial><origin xyz="-0.003343194298 0.001746444783 -0.02370175062" rpy="0 2.983777054 2.66019543"/><mass value="0.03"/><inertia ixx="1.008e-05" ixy="0" ixz="0" iyy="1.008e-05" iyz="0" izz="8.64e-06"/></inertial>
    <visual><origin xyz="-0.003343194298 0.001746444783 -0.02370175062" rpy="0 2.983777054 2.66019543"/><geometry><cylinder radius="0.024" length="0.048"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="-0.003343194298 0.001746444783 -0.02370175062" rpy="0 2.983777054 2.66019543"/><geometry><cylinder radius="0.024" length="0.048"/></geometry></collision>
    <visual><origin xyz="-0.006686388596 0.003492889565 -0.04740350124" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="-0.006686388596 0.003492889565 -0.04740350124" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry></collision>
  </link>
  <joint name="left_hand_third_finger/joint_2" type="revolute">
    <parent link="left_hand_third_finger/link_1"/><child link="left_hand_third_finger/link_2"/>
    <origin xyz="-0.0067 0.0035 -0.0475" rpy="0 0 0"/>
    <axis xyz="-0.9902867295 0 0.139040258"/>
    <limit lower="0" upper="1.57079633" velocity="1.30899694" effort="1.5"/>
    <mimic joint="left_hand_third_finger/joint_1" multiplier="1" offset="0"/>
  </joint>
  <link name="left_hand_third_finger/link_2">
    <inertial><origin xyz="-0.004178992873 0.002183055978 -0.02962718828" rpy="0 2.983777054 2.66019543"/><mass value="0.03"/><inertia ixx="1.29675e-05" ixy="0" ixz="0" iyy="1.29675e-05" iyz="0" izz="7.935e-06"/></inertial>
    <visual><origin xyz="-0.004178992873 0.002183055978 -0.02962718828" rpy="0 2.983777054 2.66019543"/><geometry><cylinder radius="0.023" length="0.06"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="-0.004178992873 0.002183055978 -0.02962718828" rpy="0 2.983777054 2.66019543"/><geometry><cylinder radius="0.023" length="0.06"/></geometry></collision>
    <visual><origin xyz="-0.008357985745 0.004366111957 -0.05925437655" rpy="0 0 0"/><geometry><sphere radius="0.023"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="-0.008357985745 0.004366111957 -0.05925437655" rpy="0 0 0"/><geometry><sphere radius="0.023"/></geometry></collision>
  </link>
  <joint name="left_hand_third_finger/joint_tip_fsr_gpai_port" type="fixed">
    <parent link="left_hand_third_finger/link_2"/><child link="left_hand_third_finger/link_tip_fsr_gpai_port"/>
    <origin xyz="-0.007661486933 0.004002269293 -0.05431651184" rpy="0 0 0"/>
  </joint>
  <link name="left_hand_third_finger/link_tip_fsr_gpai_port">
  </link>
  <joint name="right_arm/joint_1" type="revolute">
    <parent link="torso/link_3"/><child link="right_arm/link_1"/>
    <origin xyz="0 -0.25 0.4" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.22173048" upper="4.1887902" velocity="2.61799388" effort="220"/>
  </joint>
  <link name="right_arm/link_1">
    <inertial><origin xyz="0 0.023 -0.01" rpy="1.570796327 0 0"/><mass value="4.4"/><inertia ixx="0.0244391" ixy="0" ixz="0" iyy="0.0244391" iyz="0" izz="0.0133848"/></inertial>
    <visual><origin xyz="0 0.023 -0.01" rpy="1.570796327 0 0"/><geometry><cylinder radius="0.078" length="0.22"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0 0.023 -0.01" rpy="1.570796327 0 0"/><geometry><cylinder radius="0.078" length="0.22"/></geometry></collision>
  </link>
  <joint name="right_arm/joint_2" type="revolute">
    <parent link="right_arm/link_1"/><child link="right_arm/link_2"/>
    <origin xyz="0 0 -0.01" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.18166156" upper="0.34906585" velocity="2.61799388" effort="220"/>
  </joint>
  <link name="right_arm/link_2">
    <inertial><origin xyz="0 -0.005 -0.027" rpy="0 0 0"/><mass value="4.97"/><inertia ixx="0.0334647" ixy="0" ixz="0" iyy="0.0366123" iyz="0" izz="0.0299857"/></inertial>
    <visual><origin xyz="0 -0.005 -0.027" rpy="0 0 0"/><geometry><box size="0.2 0.18 0.22"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 -0.005 -0.027" rpy="0 0 0"/><geometry><box size="0.2 0.18 0.22"/></geometry></collision>
  </link>
  <joint name="right_arm/joint_3" type="revolute">
    <parent link="right_arm/link_2"/><child link="right_arm/link_3"/>
    <origin xyz="0 -0.01 -0.335" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-2.0943951" upper="2.0943951" velocity="3.31612558" effort="110"/>
  </joint>
  <link name="right_arm/link_3">
    <inertial><origin xyz="0.01 0 0.07" rpy="0 0 0"/><mass value="3.88"/><inertia ixx="0.0347027" ixy="0" ixz="0" iyy="0.0347027" iyz="0" izz="0.0112054"/></inertial>
    <visual><origin xyz="0.01 0 0.07" rpy="0 0 0"/><geometry><cylinder radius="0.076" length="0.3"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0.01 0 0.07" rpy="0 0 0"/><geometry><cylinder radius="0.076" length="0.3"/></geometry></collision>
  </link>
  <joint name="right_arm/joint_4" type="revolute">
    <parent link="right_arm/link_3"/><child link="right_arm/link_4"/>
    <origin xyz="0.02 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.174532925" upper="2.44346095" velocity="3.31612558" effort="110"/>
  </joint>
  <link name="right_arm/link_4">
    <inertial><origin xyz="-0.01 0 -0.064" rpy="0 0 0"/><mass value="3.17"/><inertia ixx="0.0249836" ixy="0" ixz="0" iyy="0.0249836" iyz="0" izz="0.0114516"/></inertial>
    <visual><origin xyz="-0.01 0 -0.064" rpy="0 0 0"/><geometry><cylinder radius="0.085" length="0.27"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="-0.01 0 -0.064" rpy="0 0 0"/><geometry><cylinder radius="0.085" length="0.27"/></geometry></collision>
  </link>
  <joint name="right_arm/joint_5" type="revolute">
    <parent link="right_arm/link_4"/><child link="right_arm/link_5"/>
    <origin xyz="-0.02 0 -0.345" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-2.96705973" upper="2.96705973" velocity="4.01425728" effort="50"/>
  </joint>
  <link name="right_arm/link_5">
    <inertial><origin xyz="0.02 0 0.05" rpy="0 0 0"/><mass value="2.37"/><inertia ixx="0.013351" ixy="0" ixz="0" iyy="0.013351" iyz="0" izz="0.0058065"/></inertial>
    <visual><origin xyz="0.02 0 0.05" rpy="0 0 0"/><geometry><cylinder radius="0.07" length="0.23"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0.02 0 0.05" rpy="0 0 0"/><geometry><cylinder radius="0.07" length="0.23"/></geometry></collision>
  </link>
  <joint name="right_arm/joint_6" type="revolute">
    <parent link="right_arm/link_5"/><child link="right_arm/link_6"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.57079633" upper="1.57079633" velocity="4.01425728" effort="50"/>
  </joint>
  <link name="right_arm/link_6">
    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="1.61"/><inertia ixx="0.00297786" ixy="0" ixz="0" iyy="0.00297786" iyz="0" izz="0.00297786"/></inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.068"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.068"/></geometry></collision>
  </link>
  <joint name="right_arm/joint_7" type="revolute">
    <parent link="right_arm/link_6"/><child link="right_arm/link_7"/>
    <origin xyz="-0.01 0.0635 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.174532925" upper="1.57079633" velocity="4.01425728" effort="30"/>
  </joint>
  <link name="right_arm/link_7">
    <inertial><origin xyz="0 -0.011 0" rpy="1.570796327 0 0"/><mass value="0.36"/><inertia ixx="0.00025956" ixy="0" ixz="0" iyy="0.00025956" iyz="0" izz="0.00039762"/></inertial>
    <visual><origin xyz="0 -0.011 0" rpy="1.570796327 0 0"/><geometry><cylinder radius="0.047" length="0.045"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 -0.011 0" rpy="1.570796327 0 0"/><geometry><cylinder radius="0.047" length="0.045"/></geometry></collision>
  </link>
  <joint name="right_arm/joint_tip" type="fixed">
    <parent link="right_arm/link_7"/><child link="right_arm/link_tip"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="right_arm/link_tip">
  </link>
  <joint name="right_hand/base_joint" type="fixed">
    <parent link="right_arm/link_tip"/><child link="right_hand/base_link"/>
    <origin xyz="0 -0.0155 0" rpy="0 0 0"/>
  </joint>
  <link name="right_hand/base_link">
    <inertial><origin xyz="0.01 -0.032 -0.085" rpy="0 0 0"/><mass value="1.6"/><inertia ixx="0.0122069" ixy="0" ixz="0" iyy="0.013278" iyz="0" izz="0.00517133"/></inertial>
    <visual><origin xyz="0.01 -0.032 -0.085" rpy="0 0 0"/><geometry><box size="0.153 0.124 0.276"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0.01 -0.032 -0.085" rpy="0 0 0"/><geometry><box size="0.153 0.124 0.276"/></geometry></collision>
  </link>
  <joint name="right_hand/palm_joint" type="fixed">
    <parent link="right_hand/base_link"/><child link="right_hand/palm_link"/>
    <origin xyz="0 0 -0.18" rpy="0 0 0"/>
  </joint>
  <link name="right_hand/palm_link">
  </link>
  <joint name="right_hand_thumb/joint_1" type="revolute">
    <parent link="right_hand/base_link"/><child link="right_hand_thumb/link_1"/>
    <origin xyz="0.04 -0.006 -0.102" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="1.32645023" velocity="1.30899694" effort="1.5"/>
  </joint>
  <link name="right_hand_thumb/link_1">
    <inertial><origin xyz="0.004278659918 0.002587096695 0" rpy="0 1.570796327 0.5438324563"/><mass value="0.03"/><inertia ixx="4.57e-06" ixy="0" ixz="0" iyy="4.57e-06" iyz="0" izz="8.64e-06"/></inertial>
    <visual><origin xyz="0.004278659918 0.002587096695 0" rpy="0 1.570796327 0.5438324563"/><geometry><cylinder radius="0.024" length="0.01"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.004278659918 0.002587096695 0" rpy="0 1.570796327 0.5438324563"/><geometry><cylinder radius="0.024" length="0.01"/></geometry></collision>
    <visual><origin xyz="0.008557319836 0.005174193389 0" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.008557319836 0.005174193389 0" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry></collision>
  </link>
  <joint name="right_hand_thumb/joint_2" type="revolute">
    <parent link="right_hand_thumb/link_1"/><child link="right_hand_thumb/link_2"/>
    <origin xyz="0.0086 0.0052 0" rpy="0 0 0"/>
    <axis xyz="-0.1780544039 0.6842090578 -0.7072160875"/>
    <limit lower="0" upper="0.610865238" velocity="1.30899694" effort="1.5"/>
  </joint>
  <link name="right_hand_thumb/link_2">
    <inertial><origin xyz="0.01936039389 0.00501748428 0" rpy="0 1.570796327 0.2535832449"/><mass value="0.03"/><inertia ixx="8.32e-06" ixy="0" ixz="0" iyy="8.32e-06" iyz="0" izz="8.64e-06"/></inertial>
    <visual><origin xyz="0.01936039389 0.00501748428 0" rpy="0 1.570796327 0.2535832449"/><geometry><cylinder radius="0.024" length="0.04"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.01936039389 0.00501748428 0" rpy="0 1.570796327 0.2535832449"/><geometry><cylinder radius="0.024" length="0.04"/></geometry></collision>
    <visual><origin xyz="0.03872078778 0.01003496856 0" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.03872078778 0.01003496856 0" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry></collision>
  </link>
  <joint name="right_hand_thumb/joint_3" type="revolute">
    <parent link="right_hand_thumb/link_2"/><child link="right_hand_thumb/link_3"/>
    <origin xyz="0.0382 0.0099 0" rpy="0 0 0"/>
    <axis xyz="-0.1780544039 0.6842090578 0.7072160875"/>
    <limit lower="0" upper="0.872664626" velocity="1.30899694" effort="1.5"/>
  </joint>
  <link name="right_hand_thumb/link_3">
    <inertial><origin xyz="0.02025103324 0.005550283185 -0.0003000153073" rpy="0 1.585083256 0.2675051813"/><mass value="0.03"/><inertia ixx="8.73e-06" ixy="0" ixz="0" iyy="8.73e-06" iyz="0" izz="8.64e-06"/></inertial>
    <visual><origin xyz="0.02025103324 0.005550283185 -0.0003000153073" rpy="0 1.585083256 0.2675051813"/><geometry><cylinder radius="0.024" length="0.042"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.02025103324 0.005550283185 -0.0003000153073" rpy="0 1.585083256 0.2675051813"/><geometry><cylinder radius="0.024" length="0.042"/></geometry></collision>
    <visual><origin xyz="0.04050206648 0.01110056637 -0.0006000306146" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.04050206648 0.01110056637 -0.0006000306146" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry></collision>
  </link>
  <joint name="right_hand_thumb/joint_4" type="revolute">
    <parent link="right_hand_thumb/link_3"/><child link="right_hand_thumb/link_4"/>
    <origin xyz="0.0405 0.0111 -0.0006" rpy="0 0 0"/>
    <axis xyz="-0.1780544039 0.6842090578 0.7072160875"/>
    <limit lower="0" upper="0.872664626" velocity="1.30899694" effort="1.5"/>
    <mimic joint="right_hand_thumb/joint_3" multiplier="1" offset="0"/>
  </joint>
  <link name="right_hand_thumb/link_4">
    <inertial><origin xyz="0.01357845249 0.009415247719 -0.005764437379" rpy="0 1.906460577 0.6062801379"/><mass value="0.03"/><inertia ixx="7.3825e-06" ixy="0" ixz="0" iyy="7.3825e-06" iyz="0" izz="8.64e-06"/></inertial>
    <visual><origin xyz="0.01357845249 0.009415247719 -0.005764437379" rpy="0 1.906460577 0.6062801379"/><geometry><cylinder radius="0.024" length="0.035"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.01357845249 0.009415247719 -0.005764437379" rpy="0 1.906460577 0.6062801379"/><geometry><cylinder radius="0.024" length="0.035"/></geometry></collision>
    <visual><origin xyz="0.02715690499 0.01883049544 -0.01152887476" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.02715690499 0.01883049544 -0.01152887476" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry></collision>
  </link>
  <joint name="right_hand_thumb/joint_tip_fsr_gpai_port" type="fixed">
    <parent link="right_hand_thumb/link_4"/><child link="right_hand_thumb/link_tip_fsr_gpai_port"/>
    <origin xyz="0.0212 0.0147 -0.009" rpy="0 0 0"/>
  </joint>
  <link name="right_hand_thumb/link_tip_fsr_gpai_port">
  </link>
  <joint name="right_hand_first_finger/joint_1" type="revolute">
    <parent link="right_hand/base_link"/><child link="right_hand_first_finger/link_1"/>
    <origin xyz="0.0475 0 -0.1674" rpy="0 0 0"/>
    <axis xyz="0.9902867295 0 0.139040258"/>
    <limit lower="0" upper="1.57079633" velocity="1.30899694" effort="1.5"/>
  </joint>
  <link name="right_hand_first_finger/link_1">
    <inertial><origin xyz="0.003343194298 -0.001746444783 -0.02370175062" rpy="0 2.983777054 -0.4813972241"/><mass value="0.03"/><inertia ixx="1.008e-05" ixy="0" ixz="0" iyy="1.008e-05" iyz="0" izz="8.64e-06"/></inertial>
    <visual><origin xyz="0.003343194298 -0.001746444783 -0.02370175062" rpy="0 2.983777054 -0.4813972241"/><geometry><cylinder radius="0.024" length="0.048"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.003343194298 -0.001746444783 -0.02370175062" rpy="0 2.983777054 -0.4813972241"/><geometry><cylinder radius="0.024" length="0.048"/></geometry></collision>
    <visual><origin xyz="0.006686388596 -0.003492889565 -0.04740350124" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0.006686388596 -0.003492889565 -0.04740350124" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry></collision>
  </link>
  <joint name="right_hand_first_finger/joint_2" type="revolute">
    <parent link="right_hand_first_finger/link_1"/><child link="right_hand_first_finger/link_2"/>
    <origin xyz="0.0067 -0.0035 -0.0475" rpy="0 0 0"/>
    <axis xyz="0.9902867295 0 0.139040258"/>
    <limit lower="0" upper="1.57079633" velocity="1.30899694" effort="1.5"/>
    <mimic joint="right_hand_first_finger/joint_1" multiplier="1" offset="0"/>
  </joint>
  <link name="right_hand_first_finger/link_2">
    <inertial><origin xyz="0.004178992873 -0.002183055978 -0.02962718828" rpy="0 2.983777054 -0.4813972241"/><mass value="0.03"/><inertia ixx="1.29675e-05" ixy="0" ixz="0" iyy="1.29675e-05" iyz="0" izz="7.935e-06"/></inertial>
    <visual><origin xyz="0.004178992873 -0.002183055978 -0.02962718828" rpy="0 2.983777054 -0.4813972241"/><geometry><cylinder radius="0.023" length="0.06"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0.004178992873 -0.002183055978 -0.02962718828" rpy="0 2.983777054 -0.4813972241"/><geometry><cylinder radius="0.023" length="0.06"/></geometry></collision>
    <visual><origin xyz="0.008357985745 -0.004366111957 -0.05925437655" rpy="0 0 0"/><geometry><sphere radius="0.023"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0.008357985745 -0.004366111957 -0.05925437655" rpy="0 0 0"/><geometry><sphere radius="0.023"/></geometry></collision>
  </link>
  <joint name="right_hand_first_finger/joint_tip_fsr_gpai_port" type="fixed">
    <parent link="right_hand_first_finger/link_2"/><child link="right_hand_first_finger/link_tip_fsr_gpai_port"/>
    <origin xyz="0.007661486933 -0.004002269293 -0.05431651184" rpy="0 0 0"/>
  </joint>
  <link name="right_hand_first_finger/link_tip_fsr_gpai_port">
  </link>
  <joint name="right_hand_second_finger/joint_1" type="revolute">
    <parent link="right_hand/base_link"/><child link="right_hand_second_finger/link_1"/>
    <origin xyz="0.01 0 -0.18" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.57079633" velocity="1.30899694" effort="1.5"/>
  </joint>
  <link name="right_hand_second_finger/link_1">
    <inertial><origin xyz="0 -0.001745366234 -0.02393645121" rpy="0 3.068804805 -1.570796327"/><mass value="0.03"/><inertia ixx="1.008e-05" ixy="0" ixz="0" iyy="1.008e-05" iyz="0" izz="8.64e-06"/></inertial>
    <visual><origin xyz="0 -0.001745366234 -0.02393645121" rpy="0 3.068804805 -1.570796327"/><geometry><cylinder radius="0.024" length="0.048"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 -0.001745366234 -0.02393645121" rpy="0 3.068804805 -1.570796327"/><geometry><cylinder radius="0.024" length="0.048"/></geometry></collision>
    <visual><origin xyz="0 -0.003490732469 -0.04787290243" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="0 -0.003490732469 -0.04787290243" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry></collision>
  </link>
  <joint name="right_hand_second_finger/joint_2" type="revolute">
    <parent link="right_hand_second_finger/link_1"/><child link="right_hand_second_finger/link_2"/>
    <origin xyz="0 -0.0035 -0.048" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.57079633" velocity="1.30899694" effort="1.5"/>
    <mimic joint="right_hand_second_finger/joint_1" multiplier="1" offset="0"/>
  </joint>
  <link name="right_hand_second_finger/link_2">
    <inertial><origin xyz="0 -0.002181707793 -0.02992056402" rpy="0 3.068804805 -1.570796327"/><mass value="0.03"/><inertia ixx="1.29675e-05" ixy="0" ixz="0" iyy="1.29675e-05" iyz="0" izz="7.935e-06"/></inertial>
    <visual><origin xyz="0 -0.002181707793 -0.02992056402" rpy="0 3.068804805 -1.570796327"/><geometry><cylinder radius="0.023" length="0.06"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 -0.002181707793 -0.02992056402" rpy="0 3.068804805 -1.570796327"/><geometry><cylinder radius="0.023" length="0.06"/></geometry></collision>
    <visual><origin xyz="0 -0.004363415586 -0.05984112803" rpy="0 0 0"/><geometry><sphere radius="0.023"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 -0.004363415586 -0.05984112803" rpy="0 0 0"/><geometry><sphere radius="0.023"/></geometry></collision>
  </link>
  <joint name="right_hand_second_finger/joint_tip_fsr_gpai_port" type="fixed">
    <parent link="right_hand_second_finger/link_2"/><child link="right_hand_second_finger/link_tip_fsr_gpai_port"/>
    <origin xyz="0 -0.00399979762 -0.05485436736" rpy="0 0 0"/>
  </joint>
  <link name="right_hand_second_finger/link_tip_fsr_gpai_port">
  </link>
  <joint name="right_hand_third_finger/joint_1" type="revolute">
    <parent link="right_hand/base_link"/><child link="right_hand_third_finger/link_1"/>
    <origin xyz="-0.0275 0 -0.1674" rpy="0 0 0"/>
    <axis xyz="0.9902867295 0 -0.139040258"/>
    <limit lower="0" upper="1.57079633" velocity="1.30899694" effort="1.5"/>
  </joint>
  <link name="right_hand_third_finger/link_1">
    <inertial><origin xyz="-0.003343194298 -0.001746444783 -0.02370175062" rpy="0 2.983777054 -2.66019543"/><mass value="0.03"/><inertia ixx="1.008e-05" ixy="0" ixz="0" iyy="1.008e-05" iyz="0" izz="8.64e-06"/></inertial>
    <visual><origin xyz="-0.003343194298 -0.001746444783 -0.02370175062" rpy="0 2.983777054 -2.66019543"/><geometry><cylinder radius="0.024" length="0.048"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="-0.003343194298 -0.001746444783 -0.02370175062" rpy="0 2.983777054 -2.66019543"/><geometry><cylinder radius="0.024" length="0.048"/></geometry></collision>
    <visual><origin xyz="-0.006686388596 -0.003492889565 -0.04740350124" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry><material name="dark"/></visual>
    <collision><origin xyz="-0.006686388596 -0.003492889565 -0.04740350124" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry></collision>
  </link>
  <joint name="right_hand_third_finger/joint_2" type="revolute">
    <parent link="right_hand_third_finger/link_1"/><child link="right_hand_third_finger/link_2"/>
    <origin xyz="-0.0067 -0.0035 -0.0475" rpy="0 0 0"/>
    <axis xyz="0.9902867295 0 -0.139040258"/>
    <limit lower="0" upper="1.57079633" velocity="1.30899694" effort="1.5"/>
    <mimic joint="right_hand_third_finger/joint_1" multiplier="1" offset="0"/>
  </joint>
  <link name="right_hand_third_finger/link_2">
    <inertial><origin xyz="-0.004178992873 -0.002183055978 -0.02962718828" rpy="0 2.983777054 -2.66019543"/><mass value="0.03"/><inertia ixx="1.29675e-05" ixy="0" ixz="0" iyy="1.29675e-05" iyz="0" izz="7.935e-06"/></inertial>
    <visual><origin xyz="-0.004178992873 -0.002183055978 -0.02962718828" rpy="0 2.983777054 -2.66019543"/><geometry><cylinder radius="0.023" length="0.06"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="-0.004178992873 -0.002183055978 -0.02962718828" rpy="0 2.983777054 -2.66019543"/><geometry><cylinder radius="0.023" length="0.06"/></geometry></collision>
    <visual><origin xyz="-0.008357985745 -0.004366111957 -0.05925437655" rpy="0 0 0"/><geometry><sphere radius="0.023"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="-0.008357985745 -0.004366111957 -0.05925437655" rpy="0 0 0"/><geometry><sphere radius="0.023"/></geometry></collision>
  </link>
  <joint name="right_hand_third_finger/joint_tip_fsr_gpai_port" type="fixed">
    <parent link="right_hand_third_finger/link_2"/><child link="right_hand_third_finger/link_tip_fsr_gpai_port"/>
    <origin xyz="-0.007661486933 -0.004002269293 -0.05431651184" rpy="0 0 0"/>
  </joint>
  <link name="right_hand_third_finger/link_tip_fsr_gpai_port">
  </link>
</robot>
