<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>slip_sensor</name>
  <version>0.1.0</version>
  <description>Two darkfield laser-mouse slip sensors: sensor model, driver node (sim, replay and evdev sources) and the streaming slip filter node (3.28), (3.29).</description>
  <maintainer email="maintainers@adaptive-grasp.dev">Adaptive grasp maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>grasp_common</exec_depend>
  <exec_depend>grasp_bag</exec_depend>
  <exec_depend>python3-evdev</exec_depend>  <!-- the evdev mouse source (imported when chosen) -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
