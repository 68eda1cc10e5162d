<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>grasp_bag</name>
  <version>0.1.0</version>
  <description>MCAP bags of the grasping graph: reader, writer, the replay sources of the sensor nodes and the grasp_bag tools (record, play, info, plot, recover).</description>
  <maintainer email="maintainers@adaptive-grasp.dev">Adaptive grasp maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>grasp_common</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <!-- *-pip: no rosdep key in rosdistro; the PyPI project is named in
       tests/test_package_deps.py and pinned in requirements.txt. -->
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>builtin_interfaces</test_depend>
  <test_depend>geometry_msgs</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
