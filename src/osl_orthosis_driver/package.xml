<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>osl_orthosis_driver</name>
  <version>0.1.0</version>
  <description>ROS 2 orthosis driver over opensourceleg's actuator API, with the SAFE driver's safety rules.</description>
  <maintainer email="maintainers@pi2aan.invalid">PI2-AAN maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>gait_common</exec_depend>
  <exec_depend>safe_orthosis_driver</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opensourceleg-pip</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
