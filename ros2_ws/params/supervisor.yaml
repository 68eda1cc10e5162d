# Parameters of the grasp_supervisor node (graph sim_grasp). Empty: the node's declared defaults
# apply. Run `grasp_supervisor --help` for the parameters, their defaults and ranges.
/**:
  ros__parameters: {}
