<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<!-- A ROS 2 package for colcon: colcon-ros-cargo builds it with cargo-ament-build, which installs
     the executable under lib/manipulability_monitor/ (for `ros2 run manipulability_monitor manipulability_monitor`) and the ament index marker. -->
<package format="3">
  <name>manipulability_monitor</name>
  <version>0.1.0</version>
  <description>Manipulability measures, velocity-ellipsoid Marker and /robot_description of the arm</description>
  <maintainer email="dev@example.org">manipulator suite developers</maintainer>
  <license>Apache-2.0</license>

  <export>
    <build_type>ament_cargo</build_type>
  </export>
</package>
