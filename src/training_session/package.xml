<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>training_session</name>
  <version>0.1.0</version>
  <description>The experimental protocol (BSLN, T-1..4, PT-1..3): the session plan and timeline, the target trajectory built from the baseline, and the session manager node.</description>
  <maintainer email="maintainers@pi2aan.invalid">PI2-AAN maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>gait_common</exec_depend>
  <exec_depend>pi2aan_controller</exec_depend>
  <exec_depend>orthosis_sim</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
