<?xml version="1.0"?>
<!-- Kinova JACO2 6-DOF non-spherical wrist with the three-finger hand (j2n6s300), modelled with primitives.
     Kinematics, limits, masses: Kinova's published figures (see README.md beside this file). Z up, metres, radians. -->
<robot name="j2n6s300">
  <material name="carbon"><color rgba="0.15 0.15 0.17 1"/></material>
  <material name="ring"><color rgba="0.55 0.55 0.6 1"/></material>
  <material name="finger"><color rgba="0.3 0.3 0.32 1"/></material>
  <link name="j2n6s300_link_base">
    <inertial><origin xyz="0 0 0.078375" rpy="0 0 0"/><mass value="0.468"/>
      <inertia ixx="0.00119518" ixy="0" ixz="0" iyy="0.00119518" iyz="0" izz="0.00047385"/></inertial>
    <visual><origin xyz="0 0 0.078375" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.15675"/></geometry><material name="carbon"/></visual>
    <collision><origin xyz="0 0 0.078375" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.15675"/></geometry></collision>
  </link>
  <joint name="j2n6s300_joint_1" type="continuous">
    <parent link="j2n6s300_link_base"/><child link="j2n6s300_link_1"/>
    <origin xyz="0 0 0.15675" rpy="0 3.1415926535 0"/>
    <axis xyz="0 0 1"/>
    <limit velocity="0.628318530717959" effort="40"/>
  </joint>
  <link name="j2n6s300_link_1">
    <inertial><origin xyz="0 0 -0.0594" rpy="0 0 0"/><mass value="0.748"/>
      <inertia ixx="0.000883575" ixy="0" ixz="0" iyy="0.000883575" iyz="0" izz="0.00075735"/></inertial>
    <visual><origin xyz="0 0 -0.0594" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.09"/></geometry><material name="carbon"/></visual>
    <collision><origin xyz="0 0 -0.0594" rpy="0 0 0"/><geometry><cylinder radius="0.045" length="0.09"/></geometry></collision>
  </link>
  <joint name="j2n6s300_joint_2" type="revolute">
    <parent link="j2n6s300_link_1"/><child link="j2n6s300_link_2"/>
    <origin xyz="0 0 -0.11875" rpy="-1.57079633 0 3.1415926535"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.820304748437335" upper="5.46288055874225" velocity="0.628318530717959" effort="80"/>
  </joint>
  <link name="j2n6s300_link_2">
    <inertial><origin xyz="0 -0.205 0" rpy="1.57079633 0 0"/><mass value="0.99"/>
      <inertia ixx="0.00938025" ixy="0" ixz="0" iyy="0.00938025" iyz="0" izz="0.000792"/></inertial>
    <visual><origin xyz="0 -0.205 0" rpy="1.57079633 0 0"/><geometry><cylinder radius="0.04" length="0.33"/></geometry><material name="carbon"/></visual>
    <collision><origin xyz="0 -0.205 0" rpy="1.57079633 0 0"/><geometry><cylinder radius="0.04" length="0.33"/></geometry></collision>
  </link>
  <joint name="j2n6s300_joint_3" type="revolute">
    <parent link="j2n6s300_link_2"/><child link="j2n6s300_link_3"/>
    <origin xyz="0 -0.41 0" rpy="0 3.1415926535 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0.331612557878923" upper="5.95157274930066" velocity="0.628318530717959" effort="40"/>
  </joint>
  <link name="j2n6s300_link_3">
    <inertial><origin xyz="0 0.1037 -0.0049" rpy="1.57079633 0 0"/><mass value="0.676"/>
      <inertia ixx="0.00147453" ixy="0" ixz="0" iyy="0.00147453" iyz="0" izz="0.00041405"/></inertial>
    <visual><origin xyz="0 0.1037 -0.0049" rpy="1.57079633 0 0"/><geometry><cylinder radius="0.035" length="0.15"/></geometry><material name="carbon"/></visual>
    <collision><origin xyz="0 0.1037 -0.0049" rpy="1.57079633 0 0"/><geometry><cylinder radius="0.035" length="0.15"/></geometry></collision>
  </link>
  <joint name="j2n6s300_joint_4" type="continuous">
    <parent link="j2n6s300_link_3"/><child link="j2n6s300_link_4"/>
    <origin xyz="0 0.2073 -0.0098" rpy="-1.57079633 0 3.1415926535"/>
    <axis xyz="0 0 1"/>
    <limit velocity="0.837758040957278" effort="20"/>
  </joint>
  <link name="j2n6s300_link_4">
    <inertial><origin xyz="0 -0.018515 -0.03207" rpy="2.61799388 0 0"/><mass value="0.426"/>
      <inertia ixx="0.000219213" ixy="0" ixz="0" iyy="0.000219213" iyz="0" izz="0.000260925"/></inertial>
    <visual><origin xyz="0 -0.018515 -0.03207" rpy="2.61799388 0 0"/><geometry><cylinder radius="0.035" length="0.05"/></geometry><material name="carbon"/></visual>
    <collision><origin xyz="0 -0.018515 -0.03207" rpy="2.61799388 0 0"/><geometry><cylinder radius="0.035" length="0.05"/></geometry></collision>
  </link>
  <joint name="j2n6s300_joint_5" type="continuous">
    <parent link="j2n6s300_link_4"/><child link="j2n6s300_link_5"/>
    <origin xyz="0 -0.03703 -0.06414" rpy="1.04719755 0 3.1415926535"/>
    <axis xyz="0 0 1"/>
    <limit velocity="0.837758040957278" effort="20"/>
  </joint>
  <link name="j2n6s300_link_5">
    <inertial><origin xyz="0 -0.018515 -0.03207" rpy="2.61799388 0 0"/><mass value="0.426"/>
      <inertia ixx="0.000219213" ixy="0" ixz="0" iyy="0.000219213" iyz="0" izz="0.000260925"/></inertial>
    <visual><origin xyz="0 -0.018515 -0.03207" rpy="2.61799388 0 0"/><geometry><cylinder radius="0.035" length="0.05"/></geometry><material name="carbon"/></visual>
    <collision><origin xyz="0 -0.018515 -0.03207" rpy="2.61799388 0 0"/><geometry><cylinder radius="0.035" length="0.05"/></geometry></collision>
  </link>
  <joint name="j2n6s300_joint_6" type="continuous">
    <parent link="j2n6s300_link_5"/><child link="j2n6s300_link_6"/>
    <origin xyz="0 -0.03703 -0.06414" rpy="1.04719755 0 3.1415926535"/>
    <axis xyz="0 0 1"/>
    <limit velocity="0.837758040957278" effort="20"/>
  </joint>
  <link name="j2n6s300_link_6">
    <inertial><origin xyz="0 0 -0.06" rpy="0 0 0"/><mass value="0.99"/>
      <inertia ixx="0.00106425" ixy="0" ixz="0" iyy="0.00106425" iyz="0" izz="0.000792"/></inertial>
    <visual><origin xyz="0 0 -0.06" rpy="0 0 0"/><geometry><cylinder radius="0.04" length="0.09"/></geometry><material name="carbon"/></visual>
    <collision><origin xyz="0 0 -0.06" rpy="0 0 0"/><geometry><cylinder radius="0.04" length="0.09"/></geometry></collision>
  </link>
  <link name="j2n6s300_end_effector"/>
  <joint name="j2n6s300_joint_end_effector" type="fixed">
    <parent link="j2n6s300_link_6"/><child link="j2n6s300_end_effector"/>
    <origin xyz="0 0 -0.16" rpy="3.1415926535 0 1.57079633"/>
  </joint>
  <joint name="j2n6s300_joint_finger_1" type="revolute">
    <parent link="j2n6s300_link_6"/><child link="j2n6s300_link_finger_1"/>
    <origin xyz="0.00279 0.03126 -0.11467" rpy="-1.70479 0.647614 1.67317"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="1.51" velocity="1" effort="2"/>
  </joint>
  <link name="j2n6s300_link_finger_1">
    <inertial><origin xyz="0.022 0 0" rpy="0 0 0"/><mass value="0.01"/>
      <inertia ixx="4.96667e-07" ixy="0" ixz="0" iyy="1.77667e-06" iyz="0" izz="1.94667e-06"/></inertial>
    <visual><origin xyz="0.022 0 0" rpy="0 0 0"/><geometry><box size="0.044 0.02 0.014"/></geometry><material name="finger"/></visual>
    <collision><origin xyz="0.022 0 0" rpy="0 0 0"/><geometry><box size="0.044 0.02 0.014"/></geometry></collision>
  </link>
  <joint name="j2n6s300_joint_finger_tip_1" type="revolute">
    <parent link="j2n6s300_link_finger_1"/><child link="j2n6s300_link_finger_tip_1"/>
    <origin xyz="0.044 -0.003 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="2" velocity="1" effort="2"/>
  </joint>
  <link name="j2n6s300_link_finger_tip_1">
    <inertial><origin xyz="0.02 0 0" rpy="0 0 0"/><mass value="0.01"/>
      <inertia ixx="3.33333e-07" ixy="0" ixz="0" iyy="1.45333e-06" iyz="0" izz="1.54667e-06"/></inertial>
    <visual><origin xyz="0.02 0 0" rpy="0 0 0"/><geometry><box size="0.04 0.016 0.012"/></geometry><material name="finger"/></visual>
    <collision><origin xyz="0.02 0 0" rpy="0 0 0"/><geometry><box size="0.04 0.016 0.012"/></geometry></collision>
  </link>
  <link name="j2n6s300_fingertip_1"/>
  <joint name="j2n6s300_joint_fingertip_1" type="fixed">
    <parent link="j2n6s300_link_finger_tip_1"/><child link="j2n6s300_fingertip_1"/>
    <origin xyz="0.04 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="j2n6s300_joint_finger_2" type="revolute">
    <parent link="j2n6s300_link_6"/><child link="j2n6s300_link_finger_2"/>
    <origin xyz="0.02226 -0.02707 -0.11482" rpy="-1.57079633 0.649262 -1.38614"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="1.51" velocity="1" effort="2"/>
  </joint>
  <link name="j2n6s300_link_finger_2">
    <inertial><origin xyz="0.022 0 0" rpy="0 0 0"/><mass value="0.01"/>
      <inertia ixx="4.96667e-07" ixy="0" ixz="0" iyy="1.77667e-06" iyz="0" izz="1.94667e-06"/></inertial>
    <visual><origin xyz="0.022 0 0" rpy="0 0 0"/><geometry><box size="0.044 0.02 0.014"/></geometry><material name="finger"/></visual>
    <collision><origin xyz="0.022 0 0" rpy="0 0 0"/><geometry><box size="0.044 0.02 0.014"/></geometry></collision>
  </link>
  <joint name="j2n6s300_joint_finger_tip_2" type="revolute">
    <parent link="j2n6s300_link_finger_2"/><child link="j2n6s300_link_finger_tip_2"/>
    <origin xyz="0.044 -0.003 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="2" velocity="1" effort="2"/>
  </joint>
  <link name="j2n6s300_link_finger_tip_2">
    <inertial><origin xyz="0.02 0 0" rpy="0 0 0"/><mass value="0.01"/>
      <inertia ixx="3.33333e-07" ixy="0" ixz="0" iyy="1.45333e-06" iyz="0" izz="1.54667e-06"/></inertial>
    <visual><origin xyz="0.02 0 0" rpy="0 0 0"/><geometry><box size="0.04 0.016 0.012"/></geometry><material name="finger"/></visual>
    <collision><origin xyz="0.02 0 0" rpy="0 0 0"/><geometry><box size="0.04 0.016 0.012"/></geometry></collision>
  </link>
  <link name="j2n6s300_fingertip_2"/>
  <joint name="j2n6s300_joint_fingertip_2" type="fixed">
    <parent link="j2n6s300_link_finger_tip_2"/><child link="j2n6s300_fingertip_2"/>
    <origin xyz="0.04 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="j2n6s300_joint_finger_3" type="revolute">
    <parent link="j2n6s300_link_6"/><child link="j2n6s300_link_finger_3"/>
    <origin xyz="-0.02226 -0.02707 -0.11482" rpy="-1.57079633 0.649262 -1.75545"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="1.51" velocity="1" effort="2"/>
  </joint>
  <link name="j2n6s300_link_finger_3">
    <inertial><origin xyz="0.022 0 0" rpy="0 0 0"/><mass value="0.01"/>
      <inertia ixx="4.96667e-07" ixy="0" ixz="0" iyy="1.77667e-06" iyz="0" izz="1.94667e-06"/></inertial>
    <visual><origin xyz="0.022 0 0" rpy="0 0 0"/><geometry><box size="0.044 0.02 0.014"/></geometry><material name="finger"/></visual>
    <collision><origin xyz="0.022 0 0" rpy="0 0 0"/><geometry><box size="0.044 0.02 0.014"/></geometry></collision>
  </link>
  <joint name="j2n6s300_joint_finger_tip_3" type="revolute">
    <parent link="j2n6s300_link_finger_3"/><child link="j2n6s300_link_finger_tip_3"/>
    <origin xyz="0.044 -0.003 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="2" velocity="1" effort="2"/>
  </joint>
  <link name="j2n6s300_link_finger_tip_3">
    <inertial><origin xyz="0.02 0 0" rpy="0 0 0"/><mass value="0.01"/>
      <inertia ixx="3.33333e-07" ixy="0" ixz="0" iyy="1.45333e-06" iyz="0" izz="1.54667e-06"/></inertial>
    <visual><origin xyz="0.02 0 0" rpy="0 0 0"/><geometry><box size="0.04 0.016 0.012"/></geometry><material name="finger"/></visual>
    <collision><origin xyz="0.02 0 0" rpy="0 0 0"/><geometry><box size="0.04 0.016 0.012"/></geometry></collision>
  </link>
  <link name="j2n6s300_fingertip_3"/>
  <joint name="j2n6s300_joint_fingertip_3" type="fixed">
    <parent link="j2n6s300_link_finger_tip_3"/><child link="j2n6s300_fingertip_3"/>
    <origin xyz="0.04 0 0" rpy="0 0 0"/>
  </joint>
</robot>
