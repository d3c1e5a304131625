<?xml version="1.0"?>
<!--
  drake_mm mobile manipulator "cyton7": a 7-DOF Cyton-Alpha-like servo arm on the same
  Pioneer 3-AT-like platform as mobile_manipulator.urdf.

  THIS MODEL IS OURS, not a vendor model: the arm's layout follows the public description
  of the Robai Cyton Alpha (7 servo joints: shoulder yaw, shoulder pitch, shoulder roll,
  elbow pitch, elbow roll, wrist pitch, wrist roll; about 0.45 m reach; servo joints of
  high gear ratio), with lengths, masses, limits, rotor inertias and gear ratios chosen by
  us: shoulder pitch 0.49 m above the floor, shoulder to elbow 0.17 m, elbow to wrist
  0.16 m, wrist pitch to the tool point 0.08 m; arm mass 1.3 kg; the shoulder yaw turns
  +-3.5 rad (more than a Cyton's +-150 deg: the paper's point stabilisation asks for
  theta_1d = pi).

  Unlike mobile_manipulator.urdf, the wheels are continuous joints with motors (as in a
  ROS model of a Pioneer): they are not arm joints (the arm joints are the actuated joints
  on the chain from the platform to the end effector), and the planar base joint added in
  code stands for the platform's drive.  The end effector is the <frame> tool_center on
  the link gripper (robot.end_effector_frame: tool_center); its x axis is the tool axis.
  Joint signs as in mobile_manipulator.urdf: pitch joints turn about -y (> 0 raises),
  roll joints about the link's x axis, the shoulder yaw counter-clockwise seen from above.
-->
<robot name="cyton7_mobile_manipulator" xmlns:drake="http://drake.mit.edu">
  <material name="pioneer_red"><color rgba="0.80 0.10 0.08 1"/></material>
  <material name="plate_black"><color rgba="0.12 0.12 0.12 1"/></material>
  <material name="tyre"><color rgba="0.05 0.05 0.05 1"/></material>
  <material name="arm_grey"><color rgba="0.55 0.57 0.60 1"/></material>
  <material name="arm_white"><color rgba="0.92 0.92 0.92 1"/></material>
  <material name="servo_blue"><color rgba="0.15 0.30 0.75 1"/></material>
  <material name="gripper_orange"><color rgba="1.0 0.55 0.0 1"/></material>
  <link name="platform">
    <inertial>
      <origin xyz="0 0 0.1940" rpy="0 0 0"/>
      <mass value="21.5"/>
      <inertia ixx="0.207117" ixy="0" ixz="0" iyy="0.420382" iyz="0" izz="0.535765"/>
    </inertial>
    <visual name="chassis">
      <origin xyz="0 0 0.1940"/>
      <geometry><box size="0.508 0.3 0.16"/></geometry>
      <material name="pioneer_red"/>
    </visual>
    <visual name="top_plate">
      <origin xyz="0 0 0.2690"/>
      <geometry><box size="0.483 0.360 0.01"/></geometry>
      <material name="plate_black"/>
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
      <material name="tyre"/>
    </visual>
  </link>
  <joint name="wheel_front_left" type="continuous">
    <parent link="platform"/><child link="wheel_front_left"/>
    <origin xyz="0.135 0.197 0.111"/>
    <axis xyz="0 1 0"/>
    <dynamics damping="0.01"/>
  </joint>
  <transmission type="SimpleTransmission" name="wheel_front_left_trans">
    <actuator name="wheel_front_left_motor">
      <drake:rotor_inertia value="3e-06"/>
      <drake:gear_ratio value="50"/>
    </actuator>
    <joint name="wheel_front_left"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <link name="wheel_front_right">
    <inertial>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.0042588" ixy="0" ixz="0" iyy="0.0042588" iyz="0" izz="0.0073926"/>
    </inertial>
    <visual>
      <origin rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.111" length="0.075"/></geometry>
      <material name="tyre"/>
    </visual>
  </link>
  <joint name="wheel_front_right" type="continuous">
    <parent link="platform"/><child link="wheel_front_right"/>
    <origin xyz="0.135 -0.197 0.111"/>
    <axis xyz="0 1 0"/>
    <dynamics damping="0.01"/>
  </joint>
  <transmission type="SimpleTransmission" name="wheel_front_right_trans">
    <actuator name="wheel_front_right_motor">
      <drake:rotor_inertia value="3e-06"/>
      <drake:gear_ratio value="50"/>
    </actuator>
    <joint name="wheel_front_right"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <link name="wheel_rear_left">
    <inertial>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.0042588" ixy="0" ixz="0" iyy="0.0042588" iyz="0" izz="0.0073926"/>
    </inertial>
    <visual>
      <origin rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.111" length="0.075"/></geometry>
      <material name="tyre"/>
    </visual>
  </link>
  <joint name="wheel_rear_left" type="continuous">
    <parent link="platform"/><child link="wheel_rear_left"/>
    <origin xyz="-0.135 0.197 0.111"/>
    <axis xyz="0 1 0"/>
    <dynamics damping="0.01"/>
  </joint>
  <transmission type="SimpleTransmission" name="wheel_rear_left_trans">
    <actuator name="wheel_rear_left_motor">
      <drake:rotor_inertia value="3e-06"/>
      <drake:gear_ratio value="50"/>
    </actuator>
    <joint name="wheel_rear_left"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <link name="wheel_rear_right">
    <inertial>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.0042588" ixy="0" ixz="0" iyy="0.0042588" iyz="0" izz="0.0073926"/>
    </inertial>
    <visual>
      <origin rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.111" length="0.075"/></geometry>
      <material name="tyre"/>
    </visual>
  </link>
  <joint name="wheel_rear_right" type="continuous">
    <parent link="platform"/><child link="wheel_rear_right"/>
    <origin xyz="-0.135 -0.197 0.111"/>
    <axis xyz="0 1 0"/>
    <dynamics damping="0.01"/>
  </joint>
  <transmission type="SimpleTransmission" name="wheel_rear_right_trans">
    <actuator name="wheel_rear_right_motor">
      <drake:rotor_inertia value="3e-06"/>
      <drake:gear_ratio value="50"/>
    </actuator>
    <joint name="wheel_rear_right"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <link name="arm_base">
    <inertial>
      <origin xyz="0 0 0.03"/>
      <mass value="0.4"/>
      <inertia ixx="0.0003225" ixy="0" ixz="0" iyy="0.0003225" iyz="0" izz="0.000405"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.03" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.06"/></geometry>
      <material name="arm_grey"/>
    </visual>
  </link>
  <joint name="arm_mount" type="fixed">
    <parent link="platform"/><child link="arm_base"/>
    <origin xyz="0.1 0 0.274"/>
  </joint>
  <link name="shoulder">
    <inertial>
      <origin xyz="0 0 0.065"/>
      <mass value="0.3"/>
      <inertia ixx="0.00049" ixy="0" ixz="0" iyy="0.00049" iyz="0" izz="0.000135"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.065" rpy="0 0 0"/>
      <geometry><cylinder radius="0.03" length="0.13"/></geometry>
      <material name="arm_white"/>
    </visual>
  </link>
  <joint name="shoulder_yaw" type="revolute">
    <parent link="arm_base"/><child link="shoulder"/>
    <origin xyz="0 0 0.06"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.5" upper="3.5" effort="6.0" velocity="1.5"/>
    <dynamics damping="0.02"/>
  </joint>
  <transmission type="SimpleTransmission" name="shoulder_yaw_trans">
    <actuator name="shoulder_yaw_motor">
      <drake:rotor_inertia value="1e-06"/>
      <drake:gear_ratio value="150"/>
    </actuator>
    <joint name="shoulder_yaw"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <link name="upper_arm_a">
    <inertial>
      <origin xyz="0.035 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="4.6875e-05" ixy="0" ixz="0" iyy="8.46875e-05" iyz="0" izz="8.46875e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.035 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.025" length="0.07"/></geometry>
      <material name="arm_white"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.03" length="0.06"/></geometry>
      <material name="servo_blue"/>
    </visual>
  </link>
  <joint name="shoulder_pitch" type="revolute">
    <parent link="shoulder"/><child link="upper_arm_a"/>
    <origin xyz="0 0 0.13"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.7" upper="1.9" effort="6.0" velocity="1.5"/>
    <dynamics damping="0.02"/>
  </joint>
  <transmission type="SimpleTransmission" name="shoulder_pitch_trans">
    <actuator name="shoulder_pitch_motor">
      <drake:rotor_inertia value="1e-06"/>
      <drake:gear_ratio value="150"/>
    </actuator>
    <joint name="shoulder_pitch"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <link name="upper_arm_b">
    <inertial>
      <origin xyz="0.05 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="4e-05" ixy="0" ixz="0" iyy="0.000186667" iyz="0" izz="0.000186667"/>
    </inertial>
    <visual>
      <origin xyz="0.05 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.02" length="0.1"/></geometry>
      <material name="arm_white"/>
    </visual>
  </link>
  <joint name="shoulder_roll" type="revolute">
    <parent link="upper_arm_a"/><child link="upper_arm_b"/>
    <origin xyz="0.07 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.6" upper="2.6" effort="4.0" velocity="1.5"/>
    <dynamics damping="0.02"/>
  </joint>
  <transmission type="SimpleTransmission" name="shoulder_roll_trans">
    <actuator name="shoulder_roll_motor">
      <drake:rotor_inertia value="1e-06"/>
      <drake:gear_ratio value="150"/>
    </actuator>
    <joint name="shoulder_roll"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <link name="forearm_a">
    <inertial>
      <origin xyz="0.035 0 0"/>
      <mass value="0.12"/>
      <inertia ixx="2.4e-05" ixy="0" ixz="0" iyy="6.1e-05" iyz="0" izz="6.1e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.035 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.02" length="0.07"/></geometry>
      <material name="arm_white"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.025" length="0.05"/></geometry>
      <material name="servo_blue"/>
    </visual>
  </link>
  <joint name="elbow_pitch" type="revolute">
    <parent link="upper_arm_b"/><child link="forearm_a"/>
    <origin xyz="0.10 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.6" upper="2.6" effort="4.0" velocity="1.5"/>
    <dynamics damping="0.02"/>
  </joint>
  <transmission type="SimpleTransmission" name="elbow_pitch_trans">
    <actuator name="elbow_pitch_motor">
      <drake:rotor_inertia value="1e-06"/>
      <drake:gear_ratio value="120"/>
    </actuator>
    <joint name="elbow_pitch"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <link name="forearm_b">
    <inertial>
      <origin xyz="0.045 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="1.92e-05" ixy="0" ixz="0" iyy="0.00011085" iyz="0" izz="0.00011085"/>
    </inertial>
    <visual>
      <origin xyz="0.045 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.016" length="0.09"/></geometry>
      <material name="arm_white"/>
    </visual>
  </link>
  <joint name="elbow_roll" type="revolute">
    <parent link="forearm_a"/><child link="forearm_b"/>
    <origin xyz="0.07 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.6" upper="2.6" effort="3.0" velocity="1.5"/>
    <dynamics damping="0.02"/>
  </joint>
  <transmission type="SimpleTransmission" name="elbow_roll_trans">
    <actuator name="elbow_roll_motor">
      <drake:rotor_inertia value="1e-06"/>
      <drake:gear_ratio value="120"/>
    </actuator>
    <joint name="elbow_roll"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <link name="wrist">
    <inertial>
      <origin xyz="0.015 0 0"/>
      <mass value="0.08"/>
      <inertia ixx="1.296e-05" ixy="0" ixz="0" iyy="1.248e-05" iyz="0" izz="1.248e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.015 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.018" length="0.03"/></geometry>
      <material name="arm_white"/>
    </visual>
    <visual>
      <origin xyz="0 0 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.02" length="0.04"/></geometry>
      <material name="servo_blue"/>
    </visual>
  </link>
  <joint name="wrist_pitch" type="revolute">
    <parent link="forearm_b"/><child link="wrist"/>
    <origin xyz="0.09 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-1.9" upper="1.9" effort="2.0" velocity="1.5"/>
    <dynamics damping="0.02"/>
  </joint>
  <transmission type="SimpleTransmission" name="wrist_pitch_trans">
    <actuator name="wrist_pitch_motor">
      <drake:rotor_inertia value="1e-06"/>
      <drake:gear_ratio value="100"/>
    </actuator>
    <joint name="wrist_pitch"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <link name="gripper">
    <inertial>
      <origin xyz="0.03 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="2e-05" ixy="0" ixz="0" iyy="3.08333e-05" iyz="0" izz="3.08333e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.025 0 0" rpy="0 1.5708 0"/>
      <geometry><cylinder radius="0.02" length="0.05"/></geometry>
      <material name="gripper_orange"/>
    </visual>
  </link>
  <joint name="wrist_roll" type="revolute">
    <parent link="wrist"/><child link="gripper"/>
    <origin xyz="0.03 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.6" upper="2.6" effort="2.0" velocity="1.5"/>
    <dynamics damping="0.02"/>
  </joint>
  <transmission type="SimpleTransmission" name="wrist_roll_trans">
    <actuator name="wrist_roll_motor">
      <drake:rotor_inertia value="1e-06"/>
      <drake:gear_ratio value="100"/>
    </actuator>
    <joint name="wrist_roll"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>
  <frame name="tool_center" link="gripper" xyz="0.05 0 0" rpy="0 0 0"/>
</robot>
