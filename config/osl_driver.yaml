# osl_orthosis_driver: an opensourceleg actuator as the orthosis (docs/porting.md).
# The safety rules are the SAFE driver's (config/driver.yaml), enforced in this node whatever the
# controller sends. The default factories give the simulated actuator and load cell over orthosis_sim;
# for hardware name a factory of your own, e.g. actuator_factory: "my_lab.ankle:make_dephy".
osl_driver:
  ros__parameters:
    actuator_factory: "osl_orthosis_driver.sim_device:make_actuator"
    loadcell_factory: "osl_orthosis_driver.sim_device:make_loadcell"
    actuator_port: "/dev/ttyACM0"
    sample_rate_hz: 100.0          # actuator loop: update, read, command (a Python loop on a shared machine keeps 100 Hz)
    publish_every: 1               # every sample on /orthosis/joint_states: 100 Hz, the paper's high-level loop
    gear_ratio: 41.5               # motor turns per ankle turn (the OSL ankle: 9 × 83/18)
    joint_sign: 1                  # +1: actuator positive = dorsiflexion
    zero_offset_deg: 0.0           # actuator output angle at the ankle's neutral
    current_kp: 40
    current_ki: 400
    current_ff: 128
    contact_threshold_n: 100.0     # load cell |fz| above this = foot down; its rising edge is the heel strike
    torque_limit_nm: 10.0          # the controller's tau_max is 5 N·m (paper Sec. III-C)
    torque_slew_nm_s: 1000.0
    command_deadline_s: 0.02
    command_watchdog_s: 0.05
    sensor_timeout_s: 0.5          # a shared 2-core machine stalls a Python loop ~0.1 s under load; hardware: 0.1
    angle_min_deg: -35.0
    angle_max_deg: 30.0
    debounce_s: 0.01
    start_enabled: true
    transparent: false
    diagnostics_hz: 1.0
    # the simulated actuator and load cell (default factories)
    sim_params_file: "orthosis_sim.yaml"   # relative: to this file
    seed: 0
    walking: true
    follow_plan: false
    body_load_n: 700.0
