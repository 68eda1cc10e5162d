# Parameters of the grasp_supervisor node (graph sim_grasp): the declared defaults, written out.
# Run `grasp_supervisor --help` for every parameter with its range; edit values here or override
# them with `grasp_graph sim_grasp --set grasp_supervisor.NAME=VALUE`.
/**:
  ros__parameters:
    rate_hz: 200.0  # supervisor step rate [Hz] range [10, 1000]
    lift_service: sim/lift  # Trigger service that starts the lift
    contact_force_n: 1.5  # initial grasp ends above this force (1.5 N in ch. 3) [N] range [1e-06, 111]
    contact_slip_m_s: 0.0001  # ... and with this much surface motion seen (0.1 mm/s) [m/s] range [1e-06, 1]
    slip_detect_m_s: 0.001  # translational slip that starts the adaptive regrasp [m/s] range [1e-06, 1]
    slip_detect_rad_s: 0.06  # rotational slip that starts the adaptive regrasp [rad/s] range [1e-06, 100]
    settle_slip_m_s: 0.0003  # v below this counts as stopped [m/s] range [1e-06, 1]
    settle_rad_s: 0.01  # w below this counts as stopped [rad/s] range [1e-06, 100]
    settle_force_frac: 0.05  # |F_e| <= this fraction of F_d counts as settled range [1e-06, 1]
    settle_s: 0.4  # calm for this long -> hold [s] range [1e-06, 600]
    settle_tau_s: 0.1  # averaging time of |v|, |w|, |F_e| for the settle test [s] range [1e-06, 600]
    lift_settle_s: 1.0  # calm this long after the lift without slip -> hold [s] range [1e-06, 600]
    lift_duration_s: 4.0  # expected lift time [s] range [1e-06, 600]
    timeout_s: 10.0  # grasp not settled this long after the lift -> timeout (10 s) [s] range [1e-06, 600]
    slip_limit_m: 0.02  # slip beyond this -> the next fallback regrasp [m] range [1e-06, 1]
    angle_limit_rad: 0.6  # rotation beyond this -> the next fallback regrasp [rad] range [1e-06, 3.2]
    flat_rate_n_s: 0.2  # |dF/dt| below this counts as force-flat [N/s] range [1e-06, 1000]
    flat_window_s: 0.3  # window of the force-flatness test [s] range [1e-06, 600]
    stale_s: 0.1  # a stream without a sample this long -> fault [s] range [1e-06, 600]
    release_force_n: 0.2  # release ends below this force [N] range [1e-06, 111]
    release_min_s: 0.5  # shortest release [s] range [1e-06, 600]
    release_max_s: 3.0  # longest release [s] range [1e-06, 600]
    hardware_force_n: 25.0  # force of the hardware-limited regrasp [N] range [1e-06, 111]
