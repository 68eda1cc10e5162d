# Parameters of the slip_filter node (graph sim_grasp): the declared defaults, written out.
# Run `slip_filter --help` for every parameter with its range; edit values here or override
# them with `grasp_graph sim_grasp --set slip_filter.NAME=VALUE`.
/**:
  ros__parameters:
    rate_hz: 1000.0  # nominal mouse rate (Butterworth design) [Hz] range [10, 10000]
    smoothing_alpha: 0.5  # exponential smoothing constant (1: none) range [0.001, 1]
    cutoff_hz: 45.0  # Butterworth cut-off [Hz] range [0.1, 4999]
    order: 3  # Butterworth order range [1, 12]
    separation: 0.035  # distance d between the mice (3.29) [m] range [0.001, 1]
