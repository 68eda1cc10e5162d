# Parameters of the fsr_driver node (graph sim_grasp). Empty: the node's declared defaults
# apply. Run `fsr_driver --help` for the parameters, their defaults and ranges.
/**:
  ros__parameters: {}
