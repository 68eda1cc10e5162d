# Parameters of the fsr_driver node (graph sim_grasp): the declared defaults, written out.
# Run `fsr_driver --help` for every parameter with its range; edit values here or override
# them with `grasp_graph sim_grasp --set fsr_driver.NAME=VALUE`.
/**:
  ros__parameters:
    source: sim  # where the force comes from {sim, replay, serial, phidget}
    rate_hz: 62.5  # sampling rate [Hz] range [1, 1000]
    exponent: 0.85  # power-law exponent of the FSR curve range [0.1, 2]
    adc_bits: 10  # ADC resolution range [1, 24]
    noise_std_v: 0.002  # voltage noise at the ADC [V] range [0, 0.5]
    seed: 2  # seed of the noise generator (-1: fresh entropy) range [-1, 2.14748e+09]
    bag: ""  # replay: bag directory or .mcap file
    replay_topic: fsr/force  # replay: the bag's FSR topic
    rate: 1.0  # replay: playback speed factor range [0.01, 100]
    start_offset: 0.0  # replay: bag time to start from, after its first message [s] range [0, 1e+06]
    start_time: 0.0  # replay: node-clock time at which start_offset plays (0: at start-up) [s] range [0, 1e+10]
    loop: false  # replay: play the bag again and again
    calibration_file: ""  # serial/phidget: calibration YAML (empty: the nominal curve)
    phidget_channel: 0  # phidget: VoltageRatioInput channel range [0, 255]
    phidget_serial: -1  # phidget: device serial number (-1: any) range [-1, 2.14748e+09]
    phidget_hub_port: -1  # phidget: VINT hub port (-1: any) range [-1, 15]
    data_interval_ms: 16  # phidget: data interval (16 ms = 62.5 Hz) [ms] range [1, 60000]
    serial_port: ""  # serial: port path, e.g. /dev/ttyUSB0
    serial_baudrate: 115200  # serial: line speed [baud] range [50, 4e+06]
    reading_kind: voltage  # serial: what a bare number is {voltage, ratio}
    reconnect_s: 1.0  # serial: seconds between attempts to reopen the port [s] range [0.05, 60]
