# The simulated grasping graph: plant and gripper driver, FSR, two laser-mouse slip
# sensors and the slip filter, the adaptive grasp controller and the supervisor.
#   grasp_graph sim_grasp              one process per node
#   grasp_graph sim_grasp --composed   all nodes in one process
description: simulated adaptive minimal-force grasp (plant, sensors, filter, controller, supervisor)
namespace: ""
parameters:
  - use_sim_time: false
nodes:
  - name: gripper_sim
    package: gripper_sim
    executable: gripper_sim
    plugin: gripper_sim.sim_node:GripperSimNode
    parameters: [sim.yaml]
  - name: gripper_driver
    package: gripper_sim
    executable: gripper_driver
    plugin: gripper_sim.driver_node:GripperDriverNode
    parameters: [driver.yaml]
  - name: fsr_driver
    package: fsr_driver
    executable: fsr_driver
    plugin: fsr_driver.driver_node:FsrDriverNode
    parameters: [fsr.yaml]
  - name: slip_sensor
    package: slip_sensor
    executable: slip_sensor
    plugin: slip_sensor.sensor_node:SlipSensorNode
    parameters: [slip_sensor.yaml]
  - name: slip_filter
    package: slip_sensor
    executable: slip_filter
    plugin: slip_sensor.filter_node:SlipFilterNode
    parameters: [slip_filter.yaml]
  - name: grasp_controller
    package: adaptive_grasp
    executable: grasp_controller
    plugin: adaptive_grasp.controller_node:GraspControllerNode
    parameters: [controller.yaml]
  - name: grasp_supervisor
    package: adaptive_grasp
    executable: grasp_supervisor
    plugin: adaptive_grasp.supervisor_node:GraspSupervisorNode
    parameters: [supervisor.yaml]
