# Parameters of the slip_filter node (graph sim_grasp). Empty: the node's declared defaults
# apply. Run `slip_filter --help` for the parameters, their defaults and ranges.
/**:
  ros__parameters: {}
