<?xml version="1.0"?>
<!--
  ABB YuMi (IRB 14000), written for TRACE from ../shared/robot/yumi_joints.csv.

  Kinematics (joint origins, axes, position and velocity limits) are the published values.
  Joints run along each arm in chain order 1, 2, 7, 3, 4, 5, 6 (the controller numbers them
  1..7, joint 7 being its first external axis); app/robot/kinematics.py maps between the two.
  Shapes are simple cylinders and boxes, the same for visual and collision: each arm link a
  cylinder on the segment between its joint and the next (the wrist's shortened, and the
  flange link_7 visual only, so that with pybullet's self-collision no two links touch in
  the nominal posture or at any wrist angle), the gripper a 70 x 50 x 60 mm housing and two
  finger pads that stay 2 mm apart when closed.
  Masses and inertias are plausible placeholders (solid shapes, 33 kg in all; the real robot
  weighs 38 kg): the public description's own (2 kg / 0.1 kg m^2 per link, effort 300) are
  placeholders too, so nobody should rely on either for dynamics. The tool centre point of each gripper is the fixed frame gripper_x_tcp,
  0.1325 m along gripper_x_base's z axis (stock fingers), at the fingertips.
  One file serves Pinocchio and pybullet; pybullet ignores <mimic>: command both fingers.
-->
<robot name="yumi">
  <material name="light_grey"><color rgba="0.82 0.82 0.80 1"/></material>
  <material name="dark_grey"><color rgba="0.25 0.25 0.27 1"/></material>
  <material name="yellow"><color rgba="0.95 0.75 0.10 1"/></material>

  <link name="world"/>
  <joint name="world_joint" type="fixed">
    <parent link="world"/>
    <child link="yumi_base_link"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
  </joint>
  <link name="yumi_base_link">
    <inertial>
      <origin xyz="-0.05 0 0.02" rpy="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="7.417e-02" ixy="0" ixz="0" iyy="6.083e-02" iyz="0" izz="1.337e-01"/>
    </inertial>
    <visual>
      <origin xyz="-0.05 0 0.02" rpy="0 0 0"/>
      <geometry><box size="0.38 0.42 0.04"/></geometry>
      <material name="light_grey"/>
    </visual>
    <collision>
      <origin xyz="-0.05 0 0.02" rpy="0 0 0"/>
      <geometry><box size="0.38 0.42 0.04"/></geometry>
    </collision>
  </link>
  <joint name="yumi_base_link_to_body" type="fixed">
    <parent link="yumi_base_link"/>
    <child link="yumi_body"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="yumi_body">
    <inertial>
      <origin xyz="-0.08 0 0.2" rpy="0 0 0"/>
      <mass value="15"/>
      <inertia ixx="2.725e-01" ixy="0" ixz="0" iyy="2.000e-01" iyz="0" izz="2.165e-01"/>
    </inertial>
    <visual>
      <origin xyz="-0.08 0 0.2" rpy="0 0 0"/>
      <geometry><box size="0.24 0.34 0.32"/></geometry>
      <material name="light_grey"/>
    </visual>
    <visual>
      <origin xyz="-0.04 0 0.41" rpy="0 0 0"/>
      <geometry><box size="0.14 0.12 0.14"/></geometry>
      <material name="light_grey"/>
    </visual>
    <collision>
      <origin xyz="-0.08 0 0.2" rpy="0 0 0"/>
      <geometry><box size="0.24 0.34 0.32"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.04 0 0.41" rpy="0 0 0"/>
      <geometry><box size="0.14 0.12 0.14"/></geometry>
    </collision>
  </link>

  <!-- right arm -->
  <joint name="yumi_joint_1_r" type="revolute">
    <parent link="yumi_body"/>
    <child link="yumi_link_1_r"/>
    <origin xyz="0.05355 -0.0725 0.41492" rpy="-0.9795 -0.5682 -2.3155"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.94088" upper="2.94088" velocity="3.14159" effort="300"/>
  </joint>
  <link name="yumi_link_1_r">
    <inertial>
      <origin xyz="0.015 0 0.05" rpy="0 0.291457 0"/>
      <mass value="1.6"/>
      <inertia ixx="2.263e-03" ixy="0" ixz="0" iyy="2.263e-03" iyz="0" izz="1.620e-03"/>
    </inertial>
    <visual>
      <origin xyz="0.015 0 0.05" rpy="0 0.291457 0"/>
      <geometry><cylinder radius="0.045" length="0.104403"/></geometry>
      <material name="light_grey"/>
    </visual>
    <collision>
      <origin xyz="0.015 0 0.05" rpy="0 0.291457 0"/>
      <geometry><cylinder radius="0.045" length="0.104403"/></geometry>
    </collision>
  </link>
  <joint name="yumi_joint_2_r" type="revolute">
    <parent link="yumi_link_1_r"/>
    <child link="yumi_link_2_r"/>
    <origin xyz="0.03 0 0.1" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.50455" upper="0.75922" velocity="3.14159" effort="300"/>
  </joint>
  <link name="yumi_link_2_r">
    <inertial>
      <origin xyz="-0.015 0.086415 0" rpy="-1.570796 -0.171868 0.171868"/>
      <mass value="1.2"/>
      <inertia ixx="3.685e-03" ixy="0" ixz="0" iyy="3.685e-03" iyz="0" izz="1.215e-03"/>
    </inertial>
    <visual>
      <origin xyz="-0.015 0.086415 0" rpy="-1.570796 -0.171868 0.171868"/>
      <geometry><cylinder radius="0.045" length="0.175414"/></geometry>
      <material name="dark_grey"/>
    </visual>
    <collision>
      <origin xyz="-0.015 0.086415 0" rpy="-1.570796 -0.171868 0.171868"/>
      <geometry><cylinder radius="0.045" length="0.175414"/></geometry>
    </collision>
  </link>
  <joint name="yumi_joint_7_r" type="revolute">
    <parent link="yumi_link_2_r"/>
    <child link="yumi_link_3_r"/>
    <origin xyz="-0.03 0.17283 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.94088" upper="2.94088" velocity="3.14159" effort="300"/>
  </joint>
  <link name="yumi_link_3_r">
    <inertial>
      <origin xyz="-0.02094 0 0.039365" rpy="0 -0.488876 0"/>
      <mass value="1"/>
      <inertia ixx="1.063e-03" ixy="0" ixz="0" iyy="1.063e-03" iyz="0" izz="8.000e-04"/>
    </inertial>
    <visual>
      <origin xyz="-0.02094 0 0.039365" rpy="0 -0.488876 0"/>
      <geometry><cylinder radius="0.04" length="0.089176"/></geometry>
      <material name="light_grey"/>
    </visual>
    <collision>
      <origin xyz="-0.02094 0 0.039365" rpy="0 -0.488876 0"/>
      <geometry><cylinder radius="0.04" length="0.089176"/></geometry>
    </collision>
  </link>
  <joint name="yumi_joint_3_r" type="revolute">
    <parent link="yumi_link_3_r"/>
    <child link="yumi_link_4_r"/>
    <origin xyz="-0.04188 0 0.07873" rpy="1.5707963267948966 -1.5707963267948966 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.15548" upper="1.39626" velocity="3.14159" effort="300"/>
  </joint>
  <link name="yumi_link_4_r">
    <inertial>
      <origin xyz="0.02025 0.082305 0" rpy="-1.570796 0.241244 -0.241244"/>
      <mass value="0.9"/>
      <inertia ixx="2.515e-03" ixy="0" ixz="0" iyy="2.515e-03" iyz="0" izz="7.200e-04"/>
    </inertial>
    <visual>
      <origin xyz="0.02025 0.082305 0" rpy="-1.570796 0.241244 -0.241244"/>
      <geometry><cylinder radius="0.04" length="0.169519"/></geometry>
      <material name="dark_grey"/>
    </visual>
    <collision>
      <origin xyz="0.02025 0.082305 0" rpy="-1.570796 0.241244 -0.241244"/>
      <geometry><cylinder radius="0.04" length="0.169519"/></geometry>
    </collision>
  </link>
  <joint name="yumi_joint_4_r" type="revolute">
    <parent link="yumi_link_4_r"/>
    <child link="yumi_link_5_r"/>
    <origin xyz="0.0405 0.16461 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-5.06145" upper="5.06145" velocity="6.98132" effort="300"/>
  </joint>
  <link name="yumi_link_5_r">
    <inertial>
      <origin xyz="-0.0135 0 0.050195" rpy="0 -0.262734 0"/>
      <mass value="0.6"/>
      <inertia ixx="5.362e-04" ixy="0" ixz="0" iyy="5.362e-04" iyz="0" izz="3.675e-04"/>
    </inertial>
    <visual>
      <origin xyz="-0.0135 0 0.050195" rpy="0 -0.262734 0"/>
      <geometry><cylinder radius="0.035" length="0.083957"/></geometry>
      <material name="light_grey"/>
    </visual>
    <collision>
      <origin xyz="-0.0135 0 0.050195" rpy="0 -0.262734 0"/>
      <geometry><cylinder radius="0.035" length="0.083957"/></geometry>
    </collision>
  </link>
  <joint name="yumi_joint_5_r" type="revolute">
    <parent link="yumi_link_5_r"/>
    <child link="yumi_link_6_r"/>
    <origin xyz="-0.027 0 0.10039" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.53589" upper="2.40855" velocity="6.98132" effort="300"/>
  </joint>
  <link name="yumi_link_6_r">
    <inertial>
      <origin xyz="0.0135 0.0145 0" rpy="-1.570796 0.749699 -0.749699"/>
      <mass value="0.4"/>
      <inertia ixx="1.479e-04" ixy="0" ixz="0" iyy="1.479e-04" iyz="0" izz="2.450e-04"/>
    </inertial>
    <visual>
      <origin xyz="0.0135 0.0145 0" rpy="-1.570796 0.749699 -0.749699"/>
      <geometry><cylinder radius="0.035" length="0.027623"/></geometry>
      <material name="dark_grey"/>
    </visual>
    <collision>
      <origin xyz="0.0135 0.0145 0" rpy="-1.570796 0.749699 -0.749699"/>
      <geometry><cylinder radius="0.035" length="0.027623"/></geometry>
    </collision>
  </link>
  <joint name="yumi_joint_6_r" type="revolute">
    <parent link="yumi_link_6_r"/>
    <child link="yumi_link_7_r"/>
    <origin xyz="0.027 0.029 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.9968" upper="3.9968" velocity="6.98132" effort="300"/>
  </joint>
  <link name="yumi_link_7_r">
    <inertial>
      <origin xyz="0 0 0.0035" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="6.872e-05" ixy="0" ixz="0" iyy="6.872e-05" iyz="0" izz="1.350e-04"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0035" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.007"/></geometry>
      <material name="light_grey"/>
    </visual>
  </link>
  <joint name="yumi_link_7_r_joint" type="fixed">
    <parent link="yumi_link_7_r"/>
    <child link="gripper_r_base"/>
    <origin xyz="0 0 0.007" rpy="0 0 3.141592653589793"/>
  </joint>
  <link name="gripper_r_base">
    <inertial>
      <origin xyz="0 0 0.054" rpy="0 0 0"/>
      <mass value="0.23"/>
      <inertia ixx="1.169e-04" ixy="0" ixz="0" iyy="1.629e-04" iyz="0" izz="1.418e-04"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.054" rpy="0 0 0"/>
      <geometry><box size="0.07 0.05 0.06"/></geometry>
      <material name="yellow"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.054" rpy="0 0 0"/>
      <geometry><box size="0.07 0.05 0.06"/></geometry>
    </collision>
  </link>
  <joint name="gripper_r_joint" type="prismatic">
    <parent link="gripper_r_base"/>
    <child link="gripper_r_finger_r"/>
    <origin xyz="0 -0.0065 0.0837" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="0" upper="0.025" velocity="2.0" effort="20"/>
  </joint>
  <link name="gripper_r_finger_r">
    <inertial>
      <origin xyz="-0.0045 0.0065 0.0244" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="4.636e-06" ixy="0" ixz="0" iyy="4.051e-06" iyz="0" izz="7.483e-07"/>
    </inertial>
    <visual>
      <origin xyz="-0.0045 0.0065 0.0244" rpy="0 0 0"/>
      <geometry><box size="0.007 0.02 0.0488"/></geometry>
      <material name="dark_grey"/>
    </visual>
    <collision>
      <origin xyz="-0.0045 0.0065 0.0244" rpy="0 0 0"/>
      <geometry><box size="0.007 0.02 0.0488"/></geometry>
    </collision>
  </link>
  <joint name="gripper_r_joint_m" type="prismatic">
    <parent link="gripper_r_base"/>
    <child link="gripper_r_finger_l"/>
    <origin xyz="0 0.0065 0.0837" rpy="0 0 3.141592653589793"/>
    <axis xyz="-1 0 0"/>
    <limit lower="0" upper="0.025" velocity="2.0" effort="20"/>
    <mimic joint="gripper_r_joint" multiplier="1" offset="0"/>
  </joint>
  <link name="gripper_r_finger_l">
    <inertial>
      <origin xyz="-0.0045 0.0065 0.0244" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="4.636e-06" ixy="0" ixz="0" iyy="4.051e-06" iyz="0" izz="7.483e-07"/>
    </inertial>
    <visual>
      <origin xyz="-0.0045 0.0065 0.0244" rpy="0 0 0"/>
      <geometry><box size="0.007 0.02 0.0488"/></geometry>
      <material name="dark_grey"/>
    </visual>
    <collision>
      <origin xyz="-0.0045 0.0065 0.0244" rpy="0 0 0"/>
      <geometry><box size="0.007 0.02 0.0488"/></geometry>
    </collision>
  </link>
  <joint name="gripper_r_tcp_joint" type="fixed">
    <parent link="gripper_r_base"/>
    <child link="gripper_r_tcp"/>
    <origin xyz="0 0 0.1325" rpy="0 0 0"/>
  </joint>
  <link name="gripper_r_tcp">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1.000e-07" ixy="0" ixz="0" iyy="1.000e-07" iyz="0" izz="1.000e-07"/>
    </inertial>
  </link>

  <!-- left arm -->
  <joint name="yumi_joint_1_l" type="revolute">
    <parent link="yumi_body"/>
    <child link="yumi_link_1_l"/>
    <origin xyz="0.05355 0.0725 0.41492" rpy="0.9781 -0.5716 2.318"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.94088" upper="2.94088" velocity="3.14159" effort="300"/>
  </joint>
  <link name="yumi_link_1_l">
    <inertial>
      <origin xyz="0.015 0 0.05" rpy="0 0.291457 0"/>
      <mass value="1.6"/>
      <inertia ixx="2.263e-03" ixy="0" ixz="0" iyy="2.263e-03" iyz="0" izz="1.620e-03"/>
    </inertial>
    <visual>
      <origin xyz="0.015 0 0.05" rpy="0 0.291457 0"/>
      <geometry><cylinder radius="0.045" length="0.104403"/></geometry>
      <material name="light_grey"/>
    </visual>
    <collision>
      <origin xyz="0.015 0 0.05" rpy="0 0.291457 0"/>
      <geometry><cylinder radius="0.045" length="0.104403"/></geometry>
    </collision>
  </link>
  <joint name="yumi_joint_2_l" type="revolute">
    <parent link="yumi_link_1_l"/>
    <child link="yumi_link_2_l"/>
    <origin xyz="0.03 0 0.1" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.50455" upper="0.75922" velocity="3.14159" effort="300"/>
  </joint>
  <link name="yumi_link_2_l">
    <inertial>
      <origin xyz="-0.015 0.086415 0" rpy="-1.570796 -0.171868 0.171868"/>
      <mass value="1.2"/>
      <inertia ixx="3.685e-03" ixy="0" ixz="0" iyy="3.685e-03" iyz="0" izz="1.215e-03"/>
    </inertial>
    <visual>
      <origin xyz="-0.015 0.086415 0" rpy="-1.570796 -0.171868 0.171868"/>
      <geometry><cylinder radius="0.045" length="0.175414"/></geometry>
      <material name="dark_grey"/>
    </visual>
    <collision>
      <origin xyz="-0.015 0.086415 0" rpy="-1.570796 -0.171868 0.171868"/>
      <geometry><cylinder radius="0.045" length="0.175414"/></geometry>
    </collision>
  </link>
  <joint name="yumi_joint_7_l" type="revolute">
    <parent link="yumi_link_2_l"/>
    <child link="yumi_link_3_l"/>
    <origin xyz="-0.03 0.17283 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.94088" upper="2.94088" velocity="3.14159" effort="300"/>
  </joint>
  <link name="yumi_link_3_l">
    <inertial>
      <origin xyz="-0.02094 0 0.039365" rpy="0 -0.488876 0"/>
      <mass value="1"/>
      <inertia ixx="1.063e-03" ixy="0" ixz="0" iyy="1.063e-03" iyz="0" izz="8.000e-04"/>
    </inertial>
    <visual>
      <origin xyz="-0.02094 0 0.039365" rpy="0 -0.488876 0"/>
      <geometry><cylinder radius="0.04" length="0.089176"/></geometry>
      <material name="light_grey"/>
    </visual>
    <collision>
      <origin xyz="-0.02094 0 0.039365" rpy="0 -0.488876 0"/>
      <geometry><cylinder radius="0.04" length="0.089176"/></geometry>
    </collision>
  </link>
  <joint name="yumi_joint_3_l" type="revolute">
    <parent link="yumi_link_3_l"/>
    <child link="yumi_link_4_l"/>
    <origin xyz="-0.04188 0 0.07873" rpy="1.5707963267948966 -1.5707963267948966 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.15548" upper="1.39626" velocity="3.14159" effort="300"/>
  </joint>
  <link name="yumi_link_4_l">
    <inertial>
      <origin xyz="0.02025 0.082305 0" rpy="-1.570796 0.241244 -0.241244"/>
      <mass value="0.9"/>
      <inertia ixx="2.515e-03" ixy="0" ixz="0" iyy="2.515e-03" iyz="0" izz="7.200e-04"/>
    </inertial>
    <visual>
      <origin xyz="0.02025 0.082305 0" rpy="-1.570796 0.241244 -0.241244"/>
      <geometry><cylinder radius="0.04" length="0.169519"/></geometry>
      <material name="dark_grey"/>
    </visual>
    <collision>
      <origin xyz="0.02025 0.082305 0" rpy="-1.570796 0.241244 -0.241244"/>
      <geometry><cylinder radius="0.04" length="0.169519"/></geometry>
    </collision>
  </link>
  <joint name="yumi_joint_4_l" type="revolute">
    <parent link="yumi_link_4_l"/>
    <child link="yumi_link_5_l"/>
    <origin xyz="0.0405 0.16461 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-5.06145" upper="5.06145" velocity="6.98132" effort="300"/>
  </joint>
  <link name="yumi_link_5_l">
    <inertial>
      <origin xyz="-0.0135 0 0.050195" rpy="0 -0.262734 0"/>
      <mass value="0.6"/>
      <inertia ixx="5.362e-04" ixy="0" ixz="0" iyy="5.362e-04" iyz="0" izz="3.675e-04"/>
    </inertial>
    <visual>
      <origin xyz="-0.0135 0 0.050195" rpy="0 -0.262734 0"/>
      <geometry><cylinder radius="0.035" length="0.083957"/></geometry>
      <material name="light_grey"/>
    </visual>
    <collision>
      <origin xyz="-0.0135 0 0.050195" rpy="0 -0.262734 0"/>
      <geometry><cylinder radius="0.035" length="0.083957"/></geometry>
    </collision>
  </link>
  <joint name="yumi_joint_5_l" type="revolute">
    <parent link="yumi_link_5_l"/>
    <child link="yumi_link_6_l"/>
    <origin xyz="-0.027 0 0.10039" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.53589" upper="2.40855" velocity="6.98132" effort="300"/>
  </joint>
  <link name="yumi_link_6_l">
    <inertial>
      <origin xyz="0.0135 0.0145 0" rpy="-1.570796 0.749699 -0.749699"/>
      <mass value="0.4"/>
      <inertia ixx="1.479e-04" ixy="0" ixz="0" iyy="1.479e-04" iyz="0" izz="2.450e-04"/>
    </inertial>
    <visual>
      <origin xyz="0.0135 0.0145 0" rpy="-1.570796 0.749699 -0.749699"/>
      <geometry><cylinder radius="0.035" length="0.027623"/></geometry>
      <material name="dark_grey"/>
    </visual>
    <collision>
      <origin xyz="0.0135 0.0145 0" rpy="-1.570796 0.749699 -0.749699"/>
      <geometry><cylinder radius="0.035" length="0.027623"/></geometry>
    </collision>
  </link>
  <joint name="yumi_joint_6_l" type="revolute">
    <parent link="yumi_link_6_l"/>
    <child link="yumi_link_7_l"/>
    <origin xyz="0.027 0.029 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.9968" upper="3.9968" velocity="6.98132" effort="300"/>
  </joint>
  <link name="yumi_link_7_l">
    <inertial>
      <origin xyz="0 0 0.0035" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="6.872e-05" ixy="0" ixz="0" iyy="6.872e-05" iyz="0" izz="1.350e-04"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0035" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.007"/></geometry>
      <material name="light_grey"/>
    </visual>
  </link>
  <joint name="yumi_link_7_l_joint" type="fixed">
    <parent link="yumi_link_7_l"/>
    <child link="gripper_l_base"/>
    <origin xyz="0 0 0.007" rpy="0 0 3.141592653589793"/>
  </joint>
  <link name="gripper_l_base">
    <inertial>
      <origin xyz="0 0 0.054" rpy="0 0 0"/>
      <mass value="0.23"/>
      <inertia ixx="1.169e-04" ixy="0" ixz="0" iyy="1.629e-04" iyz="0" izz="1.418e-04"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.054" rpy="0 0 0"/>
      <geometry><box size="0.07 0.05 0.06"/></geometry>
      <material name="yellow"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.054" rpy="0 0 0"/>
      <geometry><box size="0.07 0.05 0.06"/></geometry>
    </collision>
  </link>
  <joint name="gripper_l_joint" type="prismatic">
    <parent link="gripper_l_base"/>
    <child link="gripper_l_finger_r"/>
    <origin xyz="0 -0.0065 0.0837" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="0" upper="0.025" velocity="2.0" effort="20"/>
  </joint>
  <link name="gripper_l_finger_r">
    <inertial>
      <origin xyz="-0.0045 0.0065 0.0244" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="4.636e-06" ixy="0" ixz="0" iyy="4.051e-06" iyz="0" izz="7.483e-07"/>
    </inertial>
    <visual>
      <origin xyz="-0.0045 0.0065 0.0244" rpy="0 0 0"/>
      <geometry><box size="0.007 0.02 0.0488"/></geometry>
      <material name="dark_grey"/>
    </visual>
    <collision>
      <origin xyz="-0.0045 0.0065 0.0244" rpy="0 0 0"/>
      <geometry><box size="0.007 0.02 0.0488"/></geometry>
    </collision>
  </link>
  <joint name="gripper_l_joint_m" type="prismatic">
    <parent link="gripper_l_base"/>
    <child link="gripper_l_finger_l"/>
    <origin xyz="0 0.0065 0.0837" rpy="0 0 3.141592653589793"/>
    <axis xyz="-1 0 0"/>
    <limit lower="0" upper="0.025" velocity="2.0" effort="20"/>
    <mimic joint="gripper_l_joint" multiplier="1" offset="0"/>
  </joint>
  <link name="gripper_l_finger_l">
    <inertial>
      <origin xyz="-0.0045 0.0065 0.0244" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="4.636e-06" ixy="0" ixz="0" iyy="4.051e-06" iyz="0" izz="7.483e-07"/>
    </inertial>
    <visual>
      <origin xyz="-0.0045 0.0065 0.0244" rpy="0 0 0"/>
      <geometry><box size="0.007 0.02 0.0488"/></geometry>
      <material name="dark_grey"/>
    </visual>
    <collision>
      <origin xyz="-0.0045 0.0065 0.0244" rpy="0 0 0"/>
      <geometry><box size="0.007 0.02 0.0488"/></geometry>
    </collision>
  </link>
  <joint name="gripper_l_tcp_joint" type="fixed">
    <parent link="gripper_l_base"/>
    <child link="gripper_l_tcp"/>
    <origin xyz="0 0 0.1325" rpy="0 0 0"/>
  </joint>
  <link name="gripper_l_tcp">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1.000e-07" ixy="0" ixz="0" iyy="1.000e-07" iyz="0" izz="1.000e-07"/>
    </inertial>
  </link>
</robot>
