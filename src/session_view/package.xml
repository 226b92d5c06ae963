<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>session_view</name>
  <version>0.1.0</version>
  <description>The live session view: a node that serves the running session's plots to a browser (Bokeh).</description>
  <maintainer email="maintainers@pi2aan.invalid">PI2-AAN maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>gait_common</exec_depend>
  <exec_depend>pi2aan_controller</exec_depend>
  <exec_depend>session_analysis</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-bokeh-pip</exec_depend>
  <exec_depend>python3-tornado</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-playwright-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
