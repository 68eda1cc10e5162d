# Parameters of the gripper_sim node (graph sim_grasp): the declared defaults, written out.
# Run `gripper_sim --help` for every parameter with its range; edit values here or override
# them with `grasp_graph sim_grasp --set gripper_sim.NAME=VALUE`.
/**:
  ros__parameters:
    object: box1  # object from the catalog, or 'random' {box1, sand_bottle_284, box2, box3, sand_bottle_113, water_bottle_113, water_bottle_cyl, box3_rolled30, half_bottle, full_bottle, random}
    seed: 0  # seed of the random object range [0, 2.14748e+09]
    lift_mode: arm  # arm: the fingers rise at lift_speed; remove_base: the base is taken away at once {arm, remove_base}
    lift_speed: 0.005  # arm lift speed [m/s] range [0.0001, 0.2]
    lift_height: 0.02  # arm lift height [m] range [0.001, 0.5]
    max_speed: 0.05  # finger speed limit of the simulated gripper [m/s] range [0.001, 1]
    travel: 0.09  # finger travel (largest opening) [m] range [0.01, 0.3]
    publish_clock: false  # publish /clock (simulated time from 0) every step
    state_rate_hz: 500.0  # rate of sim/gripper/state [Hz] range [10, 1000]
    command_timeout: 0.1  # the simulated gripper stops without a velocity command for this long [s] range [0.01, 5]
    max_catch_up_steps: 40  # most 1 ms steps per timer tick; a longer stall is skipped (keep it below the driver's watchdog_timeout: a simulation further behind has its commands dropped) range [1, 1000]
    lockstep: false  # step on the command of the previous step (needs publish_clock; the others run with use_sim_time)
    lockstep_timeout: 0.1  # lockstep: step anyway after this long without the command [s] range [0.001, 1]
