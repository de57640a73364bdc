<?xml version="1.0"?>
<!--
  DENSO VP6242 (6 DOF), the target robot of seed 001.
  Kinematics: the public community description (HiveGround vp6242_macro.xacro, as copied in
  EASY-SPARC/VP6242_ROS), tabulated in shared/robot-data.md: joint origins, axes (all rpy = 0) and
  position limits in degrees J1..J6 max 160 120 160 160 120 360, min -160 -120 19 -160 -120 -360.
  Zero pose: arm straight up, flange tool0 at (-0.075, 0, 0.77).
  Velocity limits 250, 187, 250, 300, 300, 300 deg/s are from one copy of that description and are
  UNVERIFIED against a DENSO datasheet. Effort limits are ESTIMATES of this project.
  Inertials: no public data exists. The masses and inertias below are ESTIMATES of this project:
  each link a solid cylinder along its main segment (radius 30-80 mm), masses chosen so the whole
  arm weighs 11.25 kg (the maker quotes an arm on the order of 10-15 kg).
-->
<robot name="vp6242">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.0775" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.010806" ixy="0" ixz="0" iyy="0.010806" iyz="0" izz="0.0096"/>
    </inertial>
  </link>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.0625" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.006318" ixy="0" ixz="0" iyy="0.006318" iyz="0" izz="0.006125"/>
    </inertial>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0 0 0.105" rpy="0 0 0"/>
      <mass value="2.2"/>
      <inertia ixx="0.00946" ixy="0" ixz="0" iyy="0.00946" iyz="0" izz="0.00275"/>
    </inertial>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="-0.0375 0 0.02" rpy="0 0 0"/>
      <mass value="1.6"/>
      <inertia ixx="0.00292" ixy="0" ixz="0" iyy="0.00292" iyz="0" izz="0.002"/>
    </inertial>
  </link>
  <link name="link4">
    <inertial>
      <origin xyz="0 0 0.105" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.00489" ixy="0" ixz="0" iyy="0.00489" iyz="0" izz="0.00096"/>
    </inertial>
  </link>
  <link name="link5">
    <inertial>
      <origin xyz="0 0 0.035" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.000429" ixy="0" ixz="0" iyy="0.000429" iyz="0" izz="0.000368"/>
    </inertial>
  </link>
  <link name="link6">
    <inertial>
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <mass value="0.15"/>
      <inertia ixx="0.000039" ixy="0" ixz="0" iyy="0.000039" iyz="0" izz="0.000067"/>
    </inertial>
  </link>
  <link name="tool0"/>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.155" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.792526803" upper="2.792526803" velocity="4.363323" effort="40.0"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.125" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.094395102" upper="2.094395102" velocity="3.263766" effort="40.0"/>
  </joint>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 0 0.210" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.331612558" upper="2.792526803" velocity="4.363323" effort="20.0"/>
  </joint>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="-0.075 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.792526803" upper="2.792526803" velocity="5.235988" effort="6.0"/>
  </joint>
  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0 0.210" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.094395102" upper="2.094395102" velocity="5.235988" effort="6.0"/>
  </joint>
  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 0.070" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307" upper="6.283185307" velocity="5.235988" effort="3.0"/>
  </joint>
  <joint name="tool0_joint" type="fixed">
    <parent link="link6"/>
    <child link="tool0"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
</robot>
