<?xml version="1.0"?>
<!--
  drake_mm mobile manipulator.  Platform: Pioneer 3-AT-like (0.508 x 0.497 x 0.277 m,
  chassis 21.5 kg, four 1.2 kg wheels of radius 0.111 m, track 0.394 m, wheelbase 0.27 m).
  Arm: 3-DOF servo arm (Cyton-class) - theta1 yaw at the arm base, theta2 and theta3 pitch.
  The link "platform" is the root; its origin is the platform's reference point (the point
  whose velocity is u), on the ground under the body's centre.  The planar base joint
  (x, y, psi) is added in code (drake_mm.robot.model).
  Joint signs (SPEC): theta1 counter-clockwise seen from above, zero along the heading;
  theta2 > 0 raises the upper arm; theta3 < 0 bends the forearm down.  Both pitch joints
  therefore turn about -y of their parent frames.
  Link lengths l2 = 0.205 m, l3 = 0.200 m (l2 = 1.025 l3) put the arm's manipulability
  optimum at theta2 ~ 0.607, theta3 ~ -1.231 (the paper: 0.6065, -1.2346).
  Values not in public sources are ours: arm masses, rotor inertias, gear ratios, mount offset.
-->
<robot name="mobile_manipulator" xmlns:drake="http://drake.mit.edu">
  <link name="platform">
    <inertial>
      <origin xyz="0 0 0.1940" rpy="0 0 0"/>
      <mass value="21.5"/>
      <inertia ixx="0.207117" ixy="0" ixz="0" iyy="0.420382" iyz="0" izz="0.535765"/>
    </inertial>
    <visual name="chassis">
      <origin xyz="0 0 0.1940"/>
      <geometry><box size="0.508 0.3 0.16"/></geometry>
      <material name="pioneer_red"><color rgba="0.80 0.10 0.08 1"/></material>
    </visual>
    <visual name="top_plate">
      <origin xyz="0 0 0.2690"/>
      <geometry><box size="0.483 0.360 0.01"/></geometry>
      <material name="plate_black"><color rgba="0.12 0.12 0.12 1"/></material>
    </visual>
    <collision name="body">
      <origin xyz="0 0 0.1370"/>
      <geometry><box size="0.508 0.497 0.274"/></geometry>
    </collision>
  </link>
  <link name="wheel_front_left">
    <inertial>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.0042588" ixy="0" ixz="0" iyy="0.0042588" iyz="0" izz="0.0073926"/>
    </inertial>
    <visual>
      <origin rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.111" length="0.075"/></geometry>
      <material name="tyre"><color rgba="0.05 0.05 0.05 1"/></material>
    </visual>
  </link>
  <joint name="wheel_front_left_mount" type="fixed">
    <parent link="platform"/><child link="wheel_front_left"/>
    <origin xyz="0.135 0.197 0.111"/>
  </joint>
  <link name="wheel_front_right">
    <inertial>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.0042588" ixy="0" ixz="0" iyy="0.0042588" iyz="0" izz="0.0073926"/>
    </inertial>
    <visual>
      <origin rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.111" length="0.075"/></geometry>
      <material name="tyre"><color rgba="0.05 0.05 0.05 1"/></material>
    </visual>
  </link>
  <joint name="wheel_front_right_mount" type="fixed">
    <parent link="platform"/><child link="wheel_front_right"/>
    <origin xyz="0.135 -0.197 0.111"/>
  </joint>
  <link name="wheel_rear_left">
    <inertial>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.0042588" ixy="0" ixz="0" iyy="0.0042588" iyz="0" izz="0.0073926"/>
    </inertial>
    <visual>
      <origin rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.111" length="0.075"/></geometry>
      <material name="tyre"><color rgba="0.05 0.05 0.05 1"/></material>
    </visual>
  </link>
  <joint name="wheel_rear_left_mount" type="fixed">
    <parent link="platform"/><child link="wheel_rear_left"/>
    <origin xyz="-0.135 0.197 0.111"/>
  </joint>
  <link name="wheel_rear_right">
    <inertial>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.0042588" ixy="0" ixz="0" iyy="0.0042588" iyz="0" izz="0.0073926"/>
    </inertial>
    <visual>
      <origin rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.111" length="0.075"/></geometry>
      <material name="tyre"><color rgba="0.05 0.05 0.05 1"/></material>
    </visual>
  </link>
  <joint name="wheel_rear_right_mount" type="fixed">
    <parent link="platform"/><child link="wheel_rear_right"/>
    <origin xyz="-0.135 -0.197 0.111"/>
  </joint>
  <link name="arm_base">
    <inertial>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.000333333" ixy="0" ixz="0" iyy="0.000333333" iyz="0" izz="0.000426667"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.03"/>
      <geometry><cylinder radius="0.045" length="0.06"/></geometry>
      <material name="arm_grey"><color rgba="0.55 0.57 0.60 1"/></material>
    </visual>
  </link>
  <joint name="arm_mount" type="fixed">
    <parent link="platform"/><child link="arm_base"/>
    <origin xyz="0.1 0 0.274"/>
  </joint>
  <link name="turret">
    <inertial>
      <origin xyz="0 0 0.078" rpy="0 0 0"/>
      <mass value="0.45"/>
      <inertia ixx="0.00101385" ixy="0" ixz="0" iyy="0.00101385" iyz="0" izz="0.0002025"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.108"/>
      <geometry><cylinder radius="0.03" length="0.156"/></geometry>
      <material name="arm_white"><color rgba="0.92 0.92 0.92 1"/></material>
    </visual>
  </link>
  <joint name="theta1" type="revolute">
    <parent link="arm_base"/><child link="turret"/>
    <origin xyz="0 0 0.06"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.5" upper="3.5" effort="6.0" velocity="1.5"/>
    <dynamics damping="0.02"/>
  </joint>
  <transmission type="SimpleTransmission" name="theta1_trans">
    <actuator name="theta1_motor">
      <drake:rotor_inertia value="1e-06"/>
      <drake:gear_ratio value="150"/>
    </actuator>
    <joint name="theta1"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0.1025 0 0" rpy="0 0 0"/>
      <mass value="0.35"/>
      <inertia ixx="9.33333e-05" ixy="0" ixz="0" iyy="0.0012724" iyz="0" izz="0.0012724"/>
    </inertial>
    <visual>
      <origin xyz="0.1025 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.02" length="0.205"/></geometry>
      <material name="arm_white"/>
    </visual>
    <visual name="shoulder_servo">
      <origin rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.03" length="0.06"/></geometry>
      <material name="servo_blue"><color rgba="0.15 0.30 0.75 1"/></material>
    </visual>
  </link>
  <joint name="theta2" type="revolute">
    <parent link="turret"/><child link="upper_arm"/>
    <origin xyz="0 0 0.156"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.7" upper="1.9" effort="6.0" velocity="1.5"/>
    <dynamics damping="0.02"/>
  </joint>
  <transmission type="SimpleTransmission" name="theta2_trans">
    <actuator name="theta2_motor">
      <drake:rotor_inertia value="1e-06"/>
      <drake:gear_ratio value="150"/>
    </actuator>
    <joint name="theta2"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <link name="forearm">
    <inertial>
      <origin xyz="0.090 0 0" rpy="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="5.10417e-05" ixy="0" ixz="0" iyy="0.000858854" iyz="0" izz="0.000858854"/>
    </inertial>
    <visual>
      <origin xyz="0.1 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.016" length="0.2"/></geometry>
      <material name="arm_white"/>
    </visual>
    <visual name="elbow_servo">
      <origin rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.025" length="0.05"/></geometry>
      <material name="servo_blue"/>
    </visual>
  </link>
  <joint name="theta3" type="revolute">
    <parent link="upper_arm"/><child link="forearm"/>
    <origin xyz="0.205 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.6" upper="2.6" effort="4.0" velocity="1.5"/>
    <dynamics damping="0.02"/>
  </joint>
  <transmission type="SimpleTransmission" name="theta3_trans">
    <actuator name="theta3_motor">
      <drake:rotor_inertia value="1e-06"/>
      <drake:gear_ratio value="120"/>
    </actuator>
    <joint name="theta3"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <link name="end_effector">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="1.5e-05" ixy="0" ixz="0" iyy="1.5e-05" iyz="0" izz="1.5e-05"/>
    </inertial>
    <visual>
      <geometry><sphere radius="0.018"/></geometry>
      <material name="gripper_orange"><color rgba="1.0 0.55 0.0 1"/></material>
    </visual>
  </link>
  <joint name="end_effector_mount" type="fixed">
    <parent link="forearm"/><child link="end_effector"/>
    <origin xyz="0.2 0 0"/>
  </joint>
</robot>
