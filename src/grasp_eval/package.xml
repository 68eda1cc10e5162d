<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>grasp_eval</name>
  <version>0.1.0</version>
  <description>Faster-than-real-time evaluation of the grasp laws: the closed loop of plant, sensor models, slip filter, supervisor, controller and driver limits, the thesis scenarios, the Monte Carlo run, outcome classes, tables, figures.</description>
  <maintainer email="maintainers@adaptive-grasp.dev">Adaptive grasp maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>grasp_common</exec_depend>
  <exec_depend>adaptive_grasp</exec_depend>
  <exec_depend>gripper_sim</exec_depend>
  <exec_depend>fsr_driver</exec_depend>
  <exec_depend>slip_sensor</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
