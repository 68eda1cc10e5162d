# Parameters of the grasp_controller node (graph sim_grasp). Empty: the node's declared defaults
# apply. Run `grasp_controller --help` for the parameters, their defaults and ranges.
/**:
  ros__parameters: {}
