# Parameters of the fsr_driver node (graph sim_grasp): the declared defaults, written out.
# Run `fsr_driver --help` for every parameter with its range; edit values here or override
# them with `grasp_graph sim_grasp --set fsr_driver.NAME=VALUE`.
/**:
  ros__parameters:
    source: sim  # where the force comes from {sim, replay}
    rate_hz: 62.5  # sampling rate [Hz] range [1, 1000]
    exponent: 0.85  # power-law exponent of the FSR curve range [0.1, 2]
    adc_bits: 10  # ADC resolution range [1, 24]
    noise_std_v: 0.002  # voltage noise at the ADC [V] range [0, 0.5]
    seed: 2  # seed of the noise generator (-1: fresh entropy) range [-1, 2.14748e+09]
