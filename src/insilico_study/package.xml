<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>insilico_study</name>
  <version>0.1.0</version>
  <description>The in-silico trial: the in-process closed loop of the node graph's cores, populations of simulated subjects through the protocol, and the comparison of learners.</description>
  <maintainer email="maintainers@pi2aan.invalid">PI2-AAN maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>gait_common</exec_depend>
  <exec_depend>gait_phase</exec_depend>
  <exec_depend>pi2aan_controller</exec_depend>
  <exec_depend>orthosis_sim</exec_depend>
  <exec_depend>training_session</exec_depend>
  <exec_depend>session_bag</exec_depend>
  <exec_depend>session_analysis</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- Dask (insilico_study.engine, pi2aan-sweep on a cluster): not in the ROS distribution; rosdep's
       pip keys, installed with the pinned versions of constraints.txt by scripts/setup_venv.sh -->
  <exec_depend>python3-distributed-pip</exec_depend>
  <exec_depend>python3-dask-jobqueue-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
