<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>grasp_bringup</name>
  <version>0.1.0</version>
  <description>Bring-up of the grasping graph: graph runner, MCAP bag tools (record, play, info, plot, recover), graph descriptions and parameter files, the one-click demo and the live Foxglove bridge.</description>
  <maintainer email="maintainers@adaptive-grasp.dev">Adaptive grasp maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>grasp_common</exec_depend>
  <exec_depend>grasp_bag</exec_depend>
  <exec_depend>gripper_sim</exec_depend>
  <exec_depend>fsr_driver</exec_depend>
  <exec_depend>slip_sensor</exec_depend>
  <exec_depend>adaptive_grasp</exec_depend>
  <exec_depend>grasp_eval</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <!-- *-pip: no rosdep key in rosdistro; the PyPI project is named in
       tests/test_package_deps.py and pinned in requirements.txt. -->
  <exec_depend>python3-foxglove-sdk-pip</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
