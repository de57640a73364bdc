<?xml version="1.0"?>
<!--
  Planar 3R arm of the seeds: seed 000 (section 5.2, examples of redundant kinematic control)
  and seed 001 (section 2.2.3, DH table with a1, a2, a3). Link lengths L1 = 1.0 m, L2 = 1.0 m,
  L3 = 0.3 m; all three joints rotate about z, so the arm moves in the horizontal x-y plane
  (gravity along -z does no work on it).
  Inertials are NOT given by the seeds. They are this project's choice: uniform slender rods of
  1 kg per metre (mass = length, COM at mid-length, I_yy = I_zz = m L^2 / 12 about the COM; a small
  I_xx stands for a 2 cm rod radius, m r^2 / 2).
  THIS VARIANT: joint limits of +-2.6 rad (149 degrees) on all three joints, so that a motion can
  reach them (issue 32: a joint-limit scenario; seed 001 asks for limits that matter, e.g.
  +-150 degrees). Otherwise the same arm as robots/planar3r.urdf. Velocity limit 5 rad/s and effort 50 N m are this project's choice: 5 rad/s
  is 73 % of the 6.86 rad/s the default DC motor of config/planar3r.yaml reaches without load
  (v_max·gear/Ke = 48 V · 0.01 / 0.07), leaving voltage for the servo's feedback (the servo warns
  above 80 %; at 6 rad/s the demo's tip left its line by 85 mm).
-->
<robot name="planar3r">
  <link name="base_link"/>
  <link name="link1">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0833333333" iyz="0" izz="0.0833333333"/>
    </inertial>
  </link>
  <link name="link2">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0833333333" iyz="0" izz="0.0833333333"/>
    </inertial>
  </link>
  <link name="link3">
    <inertial>
      <origin xyz="0.15 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.00006" ixy="0" ixz="0" iyy="0.00225" iyz="0" izz="0.00225"/>
    </inertial>
  </link>
  <link name="tool"/>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" velocity="5.0" effort="50.0"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" velocity="5.0" effort="50.0"/>
  </joint>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" velocity="5.0" effort="50.0"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="link3"/>
    <child link="tool"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/>
  </joint>
</robot>
