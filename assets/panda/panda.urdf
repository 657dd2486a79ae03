<?xml version="1.0"?>
<!-- Franka Emika Panda, 7 DOF, with the Franka Hand (two prismatic fingers), modelled with primitives; no mesh.
     Written by hand for this project from published figures (see README.md beside this file):
     - kinematics (Craig's modified DH, every joint about its own z) and joint limits: Franka's documentation,
       "Robot and interface specifications"; hand, finger and TCP offsets: franka_description (franka_ros,
       Apache-2.0), franka_hand.xacro;
     - inertials of links 1-7: C. Gaz, M. Cognetti, A. Oliva, P. Robuffo Giordano, A. De Luca, "Dynamic
       Identification of the Franka Emika Panda Robot With Retrieval of Feasible Parameters Using Penalty-Based
       Optimization", IEEE RA-L 4(4), 2019, supplementary tables; link0, hand and fingers: franka_description;
     - collision primitives: cylinders and boxes sized from Franka's collision geometry.
     A modified-DH row (a, d, alpha) is the joint origin xyz = (a, -d sin alpha, d cos alpha), rpy = (alpha, 0, 0).
     Z up, metres, radians, kilograms. -->
<robot name="panda">
  <material name="white"><color rgba="0.92 0.92 0.92 1"/></material>
  <material name="grey"><color rgba="0.25 0.25 0.28 1"/></material>
  <material name="pad"><color rgba="0.1 0.1 0.1 1"/></material>

  <link name="panda_link0">
    <inertial><origin xyz="0 0 0.07" rpy="0 0 0"/><mass value="0.629769"/>
      <inertia ixx="0.00159542" ixy="0" ixz="0" iyy="0.00159542" iyz="0" izz="0.00113358"/></inertial>
    <visual><origin xyz="0 0 0.07" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.14"/></geometry><material name="white"/></visual>
  </link>

  <!-- joint 1: a 0, d 0.333, alpha 0 -->
  <joint name="panda_joint1" type="revolute">
    <parent link="panda_link0"/><child link="panda_link1"/>
    <origin xyz="0 0 0.333" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.175" effort="87"/>
  </joint>
  <link name="panda_link1">
    <inertial><origin xyz="0.003875 0.002081 -0.04762" rpy="0 0 0"/><mass value="4.970684"/>
      <inertia ixx="0.70337" ixy="-0.000139" ixz="0.006772" iyy="0.70661" iyz="0.019169" izz="0.009117"/></inertial>
    <visual><origin xyz="0 0 -0.096" rpy="0 0 0"/><geometry><cylinder radius="0.055" length="0.192"/></geometry><material name="white"/></visual>
    <visual><origin xyz="0 -0.037 0" rpy="1.5707963268 0 0"/><geometry><cylinder radius="0.055" length="0.184"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0 0 -0.096" rpy="0 0 0"/><geometry><cylinder radius="0.055" length="0.192"/></geometry></collision>
    <collision><origin xyz="0 -0.037 0" rpy="1.5707963268 0 0"/><geometry><cylinder radius="0.055" length="0.184"/></geometry></collision>
  </link>

  <!-- joint 2: a 0, d 0, alpha -pi/2 -->
  <joint name="panda_joint2" type="revolute">
    <parent link="panda_link1"/><child link="panda_link2"/>
    <origin xyz="0 0 0" rpy="-1.5707963268 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7628" upper="1.7628" velocity="2.175" effort="87"/>
  </joint>
  <link name="panda_link2">
    <inertial><origin xyz="-0.003141 -0.02872 0.003495" rpy="0 0 0"/><mass value="0.646926"/>
      <inertia ixx="0.007962" ixy="-0.003925" ixz="0.010254" iyy="0.02811" iyz="0.000704" izz="0.025995"/></inertial>
    <visual><origin xyz="0 0 0.037" rpy="0 0 0"/><geometry><cylinder radius="0.055" length="0.184"/></geometry><material name="white"/></visual>
    <visual><origin xyz="0 -0.097 0" rpy="1.5707963268 0 0"/><geometry><cylinder radius="0.055" length="0.194"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0 0 0.037" rpy="0 0 0"/><geometry><cylinder radius="0.055" length="0.184"/></geometry></collision>
    <collision><origin xyz="0 -0.097 0" rpy="1.5707963268 0 0"/><geometry><cylinder radius="0.055" length="0.194"/></geometry></collision>
  </link>

  <!-- joint 3: a 0, d 0.316, alpha pi/2 -->
  <joint name="panda_joint3" type="revolute">
    <parent link="panda_link2"/><child link="panda_link3"/>
    <origin xyz="0 -0.316 0" rpy="1.5707963268 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.175" effort="87"/>
  </joint>
  <link name="panda_link3">
    <inertial><origin xyz="0.027518 0.039252 -0.066502" rpy="0 0 0"/><mass value="3.228604"/>
      <inertia ixx="0.037242" ixy="-0.004761" ixz="-0.011396" iyy="0.036155" iyz="-0.012805" izz="0.01083"/></inertial>
    <visual><origin xyz="0 0 -0.0605" rpy="0 0 0"/><geometry><cylinder radius="0.055" length="0.121"/></geometry><material name="white"/></visual>
    <visual><origin xyz="0.0825 0.028 0" rpy="1.5707963268 0 0"/><geometry><cylinder radius="0.055" length="0.166"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0 0 -0.0605" rpy="0 0 0"/><geometry><cylinder radius="0.055" length="0.121"/></geometry></collision>
    <collision><origin xyz="0.0825 0.028 0" rpy="1.5707963268 0 0"/><geometry><cylinder radius="0.055" length="0.166"/></geometry></collision>
  </link>

  <!-- joint 4: a 0.0825, d 0, alpha pi/2 -->
  <joint name="panda_joint4" type="revolute">
    <parent link="panda_link3"/><child link="panda_link4"/>
    <origin xyz="0.0825 0 0" rpy="1.5707963268 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0718" upper="-0.0698" velocity="2.175" effort="87"/>
  </joint>
  <link name="panda_link4">
    <inertial><origin xyz="-0.05317 0.104419 0.027454" rpy="0 0 0"/><mass value="3.587895"/>
      <inertia ixx="0.025853" ixy="0.007796" ixz="-0.001332" iyy="0.019552" iyz="0.008641" izz="0.028323"/></inertial>
    <visual><origin xyz="0 0 0.028" rpy="0 0 0"/><geometry><cylinder radius="0.055" length="0.166"/></geometry><material name="white"/></visual>
    <visual><origin xyz="-0.0825 0.062 0" rpy="1.5707963268 0 0"/><geometry><cylinder radius="0.055" length="0.124"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0 0 0.028" rpy="0 0 0"/><geometry><cylinder radius="0.055" length="0.166"/></geometry></collision>
    <collision><origin xyz="-0.0825 0.062 0" rpy="1.5707963268 0 0"/><geometry><cylinder radius="0.055" length="0.124"/></geometry></collision>
  </link>

  <!-- joint 5: a -0.0825, d 0.384, alpha -pi/2 -->
  <joint name="panda_joint5" type="revolute">
    <parent link="panda_link4"/><child link="panda_link5"/>
    <origin xyz="-0.0825 0.384 0" rpy="-1.5707963268 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.61" effort="12"/>
  </joint>
  <link name="panda_link5">
    <inertial><origin xyz="-0.011953 0.041065 -0.038437" rpy="0 0 0"/><mass value="1.225946"/>
      <inertia ixx="0.035549" ixy="-0.002117" ixz="-0.004037" iyy="0.029474" iyz="0.000229" izz="0.008627"/></inertial>
    <visual><origin xyz="0 0 -0.2275" rpy="0 0 0"/><geometry><cylinder radius="0.055" length="0.075"/></geometry><material name="white"/></visual>
    <visual><origin xyz="0 0.08 -0.125" rpy="0 0 0"/><geometry><box size="0.056 0.05 0.15"/></geometry><material name="white"/></visual>
    <visual><origin xyz="0 0.0725 0" rpy="1.5707963268 0 0"/><geometry><cylinder radius="0.052" length="0.115"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0 0 -0.2275" rpy="0 0 0"/><geometry><cylinder radius="0.055" length="0.075"/></geometry></collision>
    <collision><origin xyz="0 0.08 -0.125" rpy="0 0 0"/><geometry><box size="0.056 0.05 0.15"/></geometry></collision>
    <collision><origin xyz="0 0.0725 0" rpy="1.5707963268 0 0"/><geometry><cylinder radius="0.052" length="0.115"/></geometry></collision>
  </link>

  <!-- joint 6: a 0, d 0, alpha pi/2 -->
  <joint name="panda_joint6" type="revolute">
    <parent link="panda_link5"/><child link="panda_link6"/>
    <origin xyz="0 0 0" rpy="1.5707963268 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.0175" upper="3.7525" velocity="2.61" effort="12"/>
  </joint>
  <link name="panda_link6">
    <inertial><origin xyz="0.060149 -0.014117 -0.010517" rpy="0 0 0"/><mass value="1.666555"/>
      <inertia ixx="0.001964" ixy="0.000109" ixz="-0.001158" iyy="0.004354" iyz="0.000341" izz="0.005433"/></inertial>
    <visual><origin xyz="0 0 0.006" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.1"/></geometry><material name="white"/></visual>
    <visual><origin xyz="0.088 0.0155 0" rpy="1.5707963268 0 0"/><geometry><cylinder radius="0.055" length="0.133"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0 0 0.006" rpy="0 0 0"/><geometry><cylinder radius="0.05" length="0.1"/></geometry></collision>
    <collision><origin xyz="0.088 0.0155 0" rpy="1.5707963268 0 0"/><geometry><cylinder radius="0.055" length="0.133"/></geometry></collision>
  </link>

  <!-- joint 7: a 0.088, d 0, alpha pi/2 -->
  <joint name="panda_joint7" type="revolute">
    <parent link="panda_link6"/><child link="panda_link7"/>
    <origin xyz="0.088 0 0" rpy="1.5707963268 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8973" upper="2.8973" velocity="2.61" effort="12"/>
  </joint>
  <link name="panda_link7">
    <inertial><origin xyz="0.010517 -0.004252 0.061597" rpy="0 0 0"/><mass value="0.735522"/>
      <inertia ixx="0.012516" ixy="-0.000428" ixz="-0.001196" iyy="0.010027" iyz="-0.000741" izz="0.004815"/></inertial>
    <visual><origin xyz="0 0 0.0795" rpy="0 0 0"/><geometry><cylinder radius="0.0445" length="0.055"/></geometry><material name="grey"/></visual>
    <collision><origin xyz="0 0 0.0795" rpy="0 0 0"/><geometry><cylinder radius="0.0445" length="0.055"/></geometry></collision>
  </link>

  <!-- the flange: d 0.107 along joint 7's axis -->
  <joint name="panda_joint8" type="fixed">
    <parent link="panda_link7"/><child link="panda_link8"/>
    <origin xyz="0 0 0.107" rpy="0 0 0"/>
  </joint>
  <link name="panda_link8"/>

  <!-- the hand: the flange turned by -pi/4 about z -->
  <joint name="panda_hand_joint" type="fixed">
    <parent link="panda_link8"/><child link="panda_hand"/>
    <origin xyz="0 0 0" rpy="0 0 -0.7853981634"/>
  </joint>
  <link name="panda_hand">
    <inertial><origin xyz="-0.01 0 0.03" rpy="0 0 0"/><mass value="0.73"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0025" iyz="0" izz="0.0017"/></inertial>
    <visual><origin xyz="0 -0.002 0.02" rpy="0 0 0"/><geometry><box size="0.063 0.204 0.092"/></geometry><material name="white"/></visual>
    <collision><origin xyz="0 -0.002 0.02" rpy="0 0 0"/><geometry><box size="0.063 0.204 0.092"/></geometry></collision>
  </link>

  <!-- the tool centre point, between the finger pads: z the approach, y the closing direction -->
  <joint name="panda_hand_tcp_joint" type="fixed">
    <parent link="panda_hand"/><child link="panda_hand_tcp"/>
    <origin xyz="0 0 0.1034" rpy="0 0 0"/>
  </joint>
  <link name="panda_hand_tcp"/>

  <!-- the fingers: prismatic along +y (left) and -y (right) of the hand, 0-0.04 m each; the pads touch at 0 -->
  <joint name="panda_finger_joint1" type="prismatic">
    <parent link="panda_hand"/><child link="panda_leftfinger"/>
    <origin xyz="0 0 0.0584" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" velocity="0.2" effort="100"/>
  </joint>
  <link name="panda_leftfinger">
    <inertial><origin xyz="0 0.0076 0.03" rpy="0 0 0"/><mass value="0.015"/>
      <inertia ixx="3.414e-06" ixy="0" ixz="0" iyy="3.508e-06" iyz="0" izz="6.71e-07"/></inertial>
    <visual><origin xyz="0 0.0115 0.018" rpy="0 0 0"/><geometry><box size="0.0175 0.008 0.036"/></geometry><material name="grey"/></visual>
    <visual><origin xyz="0 0.00758 0.04525" rpy="0 0 0"/><geometry><box size="0.0175 0.0152 0.0185"/></geometry><material name="pad"/></visual>
    <collision><origin xyz="0 0.00758 0.04525" rpy="0 0 0"/><geometry><box size="0.0175 0.0152 0.0185"/></geometry></collision>
  </link>
  <!-- the centre of the left pad -->
  <joint name="panda_leftfinger_tip_joint" type="fixed">
    <parent link="panda_leftfinger"/><child link="panda_leftfinger_tip"/>
    <origin xyz="0 0.00758 0.04525" rpy="0 0 0"/>
  </joint>
  <link name="panda_leftfinger_tip"/>

  <joint name="panda_finger_joint2" type="prismatic">
    <parent link="panda_hand"/><child link="panda_rightfinger"/>
    <origin xyz="0 0 0.0584" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.04" velocity="0.2" effort="100"/>
  </joint>
  <link name="panda_rightfinger">
    <inertial><origin xyz="0 -0.0076 0.03" rpy="0 0 0"/><mass value="0.015"/>
      <inertia ixx="3.414e-06" ixy="0" ixz="0" iyy="3.508e-06" iyz="0" izz="6.71e-07"/></inertial>
    <visual><origin xyz="0 -0.0115 0.018" rpy="0 0 0"/><geometry><box size="0.0175 0.008 0.036"/></geometry><material name="grey"/></visual>
    <visual><origin xyz="0 -0.00758 0.04525" rpy="0 0 0"/><geometry><box size="0.0175 0.0152 0.0185"/></geometry><material name="pad"/></visual>
    <collision><origin xyz="0 -0.00758 0.04525" rpy="0 0 0"/><geometry><box size="0.0175 0.0152 0.0185"/></geometry></collision>
  </link>
  <joint name="panda_rightfinger_tip_joint" type="fixed">
    <parent link="panda_rightfinger"/><child link="panda_rightfinger_tip"/>
    <origin xyz="0 -0.00758 0.04525" rpy="0 0 0"/>
  </joint>
  <link name="panda_rightfinger_tip"/>
</robot>
