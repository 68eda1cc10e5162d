# Parameters of the gripper_sim node (graph sim_grasp). Empty: the node's declared defaults
# apply. Run `gripper_sim --help` for the parameters, their defaults and ranges.
/**:
  ros__parameters: {}
