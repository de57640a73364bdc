<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<!-- A ROS 2 package for colcon: colcon-ros-cargo builds it with cargo-ament-build, which installs
     the executable under lib/joint_servo/ (for `ros2 run joint_servo joint_servo`) and the ament index marker. -->
<package format="3">
  <name>joint_servo</name>
  <version>0.1.0</version>
  <description>Joint servo: the seed&#x27;s joint control laws on a simulated DC-motor-and-gearbox plant (or an ideal joint loop), publishing joint_states</description>
  <maintainer email="dev@example.org">manipulator suite developers</maintainer>
  <license>Apache-2.0</license>

  <export>
    <build_type>ament_cargo</build_type>
  </export>
</package>
