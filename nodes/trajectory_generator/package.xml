<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<!-- A ROS 2 package for colcon: colcon-ros-cargo builds it with cargo-ament-build, which installs
     the executable under lib/trajectory_generator/ (for `ros2 run trajectory_generator trajectory_generator`) and the ament index marker. -->
<package format="3">
  <name>trajectory_generator</name>
  <version>0.1.0</version>
  <description>Quintic trajectory generator in joint and Cartesian space (angle-axis orientation) with goal validation and status</description>
  <maintainer email="dev@example.org">manipulator suite developers</maintainer>
  <license>Apache-2.0</license>

  <export>
    <build_type>ament_cargo</build_type>
  </export>
</package>
