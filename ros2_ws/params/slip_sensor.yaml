# Parameters of the slip_sensor node (graph sim_grasp): the declared defaults, written out.
# Run `slip_sensor --help` for every parameter with its range; edit values here or override
# them with `grasp_graph sim_grasp --set slip_sensor.NAME=VALUE`.
/**:
  ros__parameters:
    source: sim  # where the mouse motion comes from {sim, replay, evdev}
    dpi: 4000.0  # mouse resolution [counts/inch] range [100, 50000]
    spurious_count_prob: 0.0001  # probability of a +-1 count glitch per report range [0, 1]
    scale_std: 0.0  # relative spread of each mouse's resolution range [0, 0.49]
    seed: 1  # seed of the glitch generator (-1: fresh entropy) range [-1, 2.14748e+09]
    bag: ""  # replay: bag directory or .mcap file
    replay_topic1: slip_sensor/sensor1/position  # replay: the bag's mouse-1 topic
    replay_topic2: slip_sensor/sensor2/position  # replay: the bag's mouse-2 topic
    rate: 1.0  # replay: playback speed factor range [0.01, 100]
    start_offset: 0.0  # replay: bag time to start from, after its first message [s] range [0, 1e+06]
    start_time: 0.0  # replay: node-clock time at which start_offset plays (0: at start-up) [s] range [0, 1e+10]
    loop: false  # replay: play the bag again and again
    mouse1_device: ""  # evdev: selector of mouse 1 (uniq:, phys:, name: or a /dev/input path)
    mouse2_device: ""  # evdev: selector of mouse 2, on the side of the object's centre of mass
    mouse1_axis: rel_y  # evdev: device axis of mouse 1 along the finger {rel_x, rel_y}
    mouse2_axis: rel_y  # evdev: device axis of mouse 2 along the finger {rel_x, rel_y}
    mouse1_sign: 1  # evdev: +1 or -1 so that +y is along gravity (mouse 1) range [-1, 1]
    mouse2_sign: 1  # evdev: +1 or -1 so that +y is along gravity (mouse 2) range [-1, 1]
    grab: true  # evdev: grab the mice so they do not move the cursor
    reconnect_s: 1.0  # evdev: seconds between looks for a missing mouse [s] range [0.05, 60]
