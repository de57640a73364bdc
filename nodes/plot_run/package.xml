<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<!-- A ROS 2 package for colcon: colcon-ros-cargo builds it with cargo-ament-build, which installs
     the executable under lib/plot_run/ (for `ros2 run plot_run plot_run`) and the ament index marker. -->
<package format="3">
  <name>plot_run</name>
  <version>0.1.0</version>
  <description>Turns a recorded run (send_goal --record CSV) into SVG and PNG figures like the seeds&#x27;</description>
  <maintainer email="dev@example.org">manipulator suite developers</maintainer>
  <license>Apache-2.0</license>

  <export>
    <build_type>ament_cargo</build_type>
  </export>
</package>
