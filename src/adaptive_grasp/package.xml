<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>adaptive_grasp</name>
  <version>0.1.0</version>
  <description>Minimal-force adaptive grasp control: chapter-2 backstepping and nested laws, chapter-3 switched law (3.27), baselines, supervisor flowchart, controller and supervisor nodes.</description>
  <maintainer email="maintainers@adaptive-grasp.dev">Adaptive grasp maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>grasp_common</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
