# Parameters of the slip_sensor node (graph sim_grasp): the declared defaults, written out.
# Run `slip_sensor --help` for every parameter with its range; edit values here or override
# them with `grasp_graph sim_grasp --set slip_sensor.NAME=VALUE`.
/**:
  ros__parameters:
    source: sim  # where the mouse motion comes from {sim, replay}
    dpi: 4000.0  # mouse resolution [counts/inch] range [100, 50000]
    spurious_count_prob: 0.0001  # probability of a +-1 count glitch per report range [0, 1]
    scale_std: 0.0  # relative spread of each mouse's resolution range [0, 0.49]
    seed: 1  # seed of the glitch generator (-1: fresh entropy) range [-1, 2.14748e+09]
