# Parameters of the slip_sensor node (graph sim_grasp). Empty: the node's declared defaults
# apply. Run `slip_sensor --help` for the parameters, their defaults and ranges.
/**:
  ros__parameters: {}
