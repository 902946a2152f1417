<?xml version="1.0"?>
<!-- Kinova Gen3 7-DOF (vision module) with a 2F-85-style parallel gripper, written for assemblyrl
     from Kinova's published kinematics (joint origins and axes), joint limits and speeds, and
     link masses and inertias; geometry is simple cylinders and boxes. -->
<robot name="kinova_gen3_2f85">
  <link name="base_link">
    <inertial>
      <origin xyz="-0.000648 -0.000166 0.084487" rpy="0 0 0"/>
      <mass value="1.697"/>
      <inertia ixx="0.004622" ixy="9e-06" ixz="6e-05" iyy="0.004495" iyz="9e-06" izz="0.002079"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.078" rpy="0 0 0"/>
      <geometry><cylinder radius="0.048" length="0.156"/></geometry>
      <material name="gen3_grey"><color rgba="0.75 0.75 0.78 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.078" rpy="0 0 0"/>
      <geometry><cylinder radius="0.048" length="0.156"/></geometry>
    </collision>
  </link>
  <joint name="joint_1" type="continuous">
    <origin xyz="0 0 0.15643" rpy="3.1415926536 0 0"/>
    <parent link="base_link"/>
    <child link="shoulder_link"/>
    <axis xyz="0 0 1"/>
    <limit effort="39" velocity="1.3963"/>
  </joint>
  <link name="shoulder_link">
    <inertial>
      <origin xyz="-2.3e-05 -0.010364 -0.07336" rpy="0 0 0"/>
      <mass value="1.3773"/>
      <inertia ixx="0.00457" ixy="1e-06" ixz="2e-06" iyy="0.004831" iyz="0.000448" izz="0.001409"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.064" rpy="0 0 0"/>
      <geometry><cylinder radius="0.046" length="0.128"/></geometry>
      <material name="gen3_grey"><color rgba="0.75 0.75 0.78 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 -0.064" rpy="0 0 0"/>
      <geometry><cylinder radius="0.046" length="0.128"/></geometry>
    </collision>
  </link>
  <joint name="joint_2" type="revolute">
    <origin xyz="0 0.005375 -0.12838" rpy="1.5707963268 0 0"/>
    <parent link="shoulder_link"/>
    <child link="half_arm_1_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.24" upper="2.24" effort="39" velocity="1.3963"/>
  </joint>
  <link name="half_arm_1_link">
    <inertial>
      <origin xyz="-4.4e-05 -0.09958 -0.013278" rpy="0 0 0"/>
      <mass value="1.1636"/>
      <inertia ixx="0.011088" ixy="5e-06" ixz="0" iyy="0.001072" iyz="-0.000691" izz="0.011255"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.105 -0.006" rpy="1.5707963268 0 0"/>
      <geometry><cylinder radius="0.042" length="0.21"/></geometry>
      <material name="gen3_grey"><color rgba="0.75 0.75 0.78 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 -0.105 -0.006" rpy="1.5707963268 0 0"/>
      <geometry><cylinder radius="0.042" length="0.21"/></geometry>
    </collision>
  </link>
  <joint name="joint_3" type="continuous">
    <origin xyz="0 -0.21038 -0.006375" rpy="-1.5707963268 0 0"/>
    <parent link="half_arm_1_link"/>
    <child link="half_arm_2_link"/>
    <axis xyz="0 0 1"/>
    <limit effort="39" velocity="1.3963"/>
  </joint>
  <link name="half_arm_2_link">
    <inertial>
      <origin xyz="-4.4e-05 -0.006641 -0.117892" rpy="0 0 0"/>
      <mass value="1.1636"/>
      <inertia ixx="0.010932" ixy="0" ixz="-7e-06" iyy="0.011127" iyz="0.000606" izz="0.001043"/>
    </inertial>
    <visual>
      <origin xyz="0 0.006 -0.105" rpy="0 0 0"/>
      <geometry><cylinder radius="0.042" length="0.21"/></geometry>
      <material name="gen3_grey"><color rgba="0.75 0.75 0.78 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0.006 -0.105" rpy="0 0 0"/>
      <geometry><cylinder radius="0.042" length="0.21"/></geometry>
    </collision>
  </link>
  <joint name="joint_4" type="revolute">
    <origin xyz="0 0.006375 -0.21038" rpy="1.5707963268 0 0"/>
    <parent link="half_arm_2_link"/>
    <child link="forearm_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.57" upper="2.57" effort="39" velocity="1.3963"/>
  </joint>
  <link name="forearm_link">
    <inertial>
      <origin xyz="-1.8e-05 -0.075478 -0.015006" rpy="0 0 0"/>
      <mass value="0.9302"/>
      <inertia ixx="0.008147" ixy="-1e-06" ixz="0" iyy="0.000631" iyz="-0.0005" izz="0.008316"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.104 -0.006" rpy="1.5707963268 0 0"/>
      <geometry><cylinder radius="0.037" length="0.208"/></geometry>
      <material name="gen3_grey"><color rgba="0.75 0.75 0.78 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 -0.104 -0.006" rpy="1.5707963268 0 0"/>
      <geometry><cylinder radius="0.037" length="0.208"/></geometry>
    </collision>
  </link>
  <joint name="joint_5" type="continuous">
    <origin xyz="0 -0.20843 -0.006375" rpy="-1.5707963268 0 0"/>
    <parent link="forearm_link"/>
    <child link="spherical_wrist_1_link"/>
    <axis xyz="0 0 1"/>
    <limit effort="9" velocity="1.2218"/>
  </joint>
  <link name="spherical_wrist_1_link">
    <inertial>
      <origin xyz="1e-06 -0.009432 -0.063883" rpy="0 0 0"/>
      <mass value="0.6781"/>
      <inertia ixx="0.001596" ixy="0" ixz="0" iyy="0.001607" iyz="0.000256" izz="0.000399"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.053" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.106"/></geometry>
      <material name="gen3_grey"><color rgba="0.75 0.75 0.78 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 -0.053" rpy="0 0 0"/>
      <geometry><cylinder radius="0.035" length="0.106"/></geometry>
    </collision>
  </link>
  <joint name="joint_6" type="revolute">
    <origin xyz="0 0.00017505 -0.10593" rpy="1.5707963268 0 0"/>
    <parent link="spherical_wrist_1_link"/>
    <child link="spherical_wrist_2_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.09" upper="2.09" effort="9" velocity="1.2218"/>
  </joint>
  <link name="spherical_wrist_2_link">
    <inertial>
      <origin xyz="1e-06 -0.045483 -0.00965" rpy="0 0 0"/>
      <mass value="0.6781"/>
      <inertia ixx="0.001641" ixy="0" ixz="0" iyy="0.00041" iyz="-0.000278" izz="0.001641"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.053 0" rpy="1.5707963268 0 0"/>
      <geometry><cylinder radius="0.035" length="0.106"/></geometry>
      <material name="gen3_grey"><color rgba="0.75 0.75 0.78 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 -0.053 0" rpy="1.5707963268 0 0"/>
      <geometry><cylinder radius="0.035" length="0.106"/></geometry>
    </collision>
  </link>
  <joint name="joint_7" type="continuous">
    <origin xyz="0 -0.10593 -0.00017505" rpy="-1.5707963268 0 0"/>
    <parent link="spherical_wrist_2_link"/>
    <child link="bracelet_link"/>
    <axis xyz="0 0 1"/>
    <limit effort="9" velocity="1.2218"/>
  </joint>
  <link name="bracelet_link">
    <inertial>
      <origin xyz="-0.000281 -0.011402 -0.029798" rpy="0 0 0"/>
      <mass value="0.5006"/>
      <inertia ixx="0.000587" ixy="3e-06" ixz="3e-06" iyy="0.000369" iyz="0.000118" izz="0.000609"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.031" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.062"/></geometry>
      <material name="gen3_grey"><color rgba="0.75 0.75 0.78 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 -0.031" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.062"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 -0.05 -0.058" rpy="0 0 0"/>
      <geometry><box size="0.05 0.03 0.012"/></geometry>
      <material name="gen3_dark"><color rgba="0.2 0.2 0.22 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 -0.05 -0.058" rpy="0 0 0"/>
      <geometry><box size="0.05 0.03 0.012"/></geometry>
    </collision>
  </link>
  <joint name="end_effector" type="fixed">
    <origin xyz="0 0 -0.061525" rpy="3.1415926536 0 0"/>
    <parent link="bracelet_link"/>
    <child link="end_effector_link"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="end_effector_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1e-05"/>
      <inertia ixx="1e-09" ixy="0" ixz="0" iyy="1e-09" iyz="0" izz="1e-09"/>
    </inertial>
  </link>
  <joint name="camera_color" type="fixed">
    <origin xyz="0 0.05639 -0.00305" rpy="3.1415926536 3.1415926536 0"/>
    <parent link="end_effector_link"/>
    <child link="camera_color_frame"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="camera_color_frame">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1e-05"/>
      <inertia ixx="1e-09" ixy="0" ixz="0" iyy="1e-09" iyz="0" izz="1e-09"/>
    </inertial>
  </link>
  <joint name="gripper_mount" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="end_effector_link"/>
    <child link="gripper_base_link"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="gripper_base_link">
    <inertial>
      <origin xyz="0 0 0.045" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.0006" ixy="0" ixz="0" iyy="0.0006" iyz="0" izz="0.0004"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.012" rpy="0 0 0"/>
      <geometry><cylinder radius="0.038" length="0.024"/></geometry>
      <material name="gen3_dark"><color rgba="0.2 0.2 0.22 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.012" rpy="0 0 0"/>
      <geometry><cylinder radius="0.038" length="0.024"/></geometry>
    </collision>
    <visual>
      <origin xyz="0 0 0.062" rpy="0 0 0"/>
      <geometry><box size="0.11 0.036 0.076"/></geometry>
      <material name="gen3_dark"><color rgba="0.2 0.2 0.22 1"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.062" rpy="0 0 0"/>
      <geometry><box size="0.11 0.036 0.076"/></geometry>
    </collision>
  </link>
  <joint name="left_finger_joint" type="prismatic">
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <parent link="gripper_base_link"/>
    <child link="left_finger_link"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.0" upper="0.0425" effort="117.5" velocity="0.075"/>
  </joint>
  <link name="left_finger_link">
    <inertial>
      <origin xyz="0.007 0 0.025" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="2e-05" ixy="0" ixz="0" iyy="2e-05" iyz="0" izz="1e-05"/>
    </inertial>
    <visual>
      <origin xyz="0.007 0 0.025" rpy="0 0 0"/>
      <geometry><box size="0.014 0.022 0.05"/></geometry>
      <material name="gen3_black"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="0.007 0 0.025" rpy="0 0 0"/>
      <geometry><box size="0.014 0.022 0.05"/></geometry>
    </collision>
  </link>
  <joint name="right_finger_joint" type="prismatic">
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <parent link="gripper_base_link"/>
    <child link="right_finger_link"/>
    <axis xyz="-1 0 0"/>
    <limit lower="0.0" upper="0.0425" effort="117.5" velocity="0.075"/>
  </joint>
  <link name="right_finger_link">
    <inertial>
      <origin xyz="-0.007 0 0.025" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="2e-05" ixy="0" ixz="0" iyy="2e-05" iyz="0" izz="1e-05"/>
    </inertial>
    <visual>
      <origin xyz="-0.007 0 0.025" rpy="0 0 0"/>
      <geometry><box size="0.014 0.022 0.05"/></geometry>
      <material name="gen3_black"><color rgba="0.1 0.1 0.1 1"/></material>
    </visual>
    <collision>
      <origin xyz="-0.007 0 0.025" rpy="0 0 0"/>
      <geometry><box size="0.014 0.022 0.05"/></geometry>
    </collision>
  </link>
  <joint name="tool" type="fixed">
    <origin xyz="0 0 0.142" rpy="0 0 1.5707963268"/>
    <parent link="gripper_base_link"/>
    <child link="tool_link"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="tool_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1e-05"/>
      <inertia ixx="1e-09" ixy="0" ixz="0" iyy="1e-09" iyz="0" izz="1e-09"/>
    </inertial>
  </link>
</robot>
