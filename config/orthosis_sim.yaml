# ROS 2 parameter file of the simulated orthosis (orthosis_sim_node), also read in-process
# (SimConfig.from_params_file ignores the node-only keys at the bottom).
orthosis_sim:
  ros__parameters:
    # sensors and plant
    sample_rate_hz: 100.0          # the paper's 100 Hz high-level loop (up to 1000.0)
    physics_rate_hz: 1000.0        # fixed physics step; integer multiple of sample_rate_hz
    torque_bandwidth_hz: 20.0      # Bowden-cable torque loop (the paper closes it at 400 Hz)
    torque_damping_ratio: 0.7
    torque_limit_nm: 10.0          # the motor saturates here; ./run_session.sh refuses a tau_max_nm above it
    torque_noise_nm: 0.02          # load cells
    angle_noise_deg: 0.02
    encoder_counts_per_rev: 8000   # 2000-line quadrature encoder
    velocity_cutoff_hz: 25.0
    # foot switches
    event_latency_s: 0.01
    event_jitter_s: 0.005
    event_miss_rate: 0.0
    event_spurious_rate: 0.0
    # who wears it (-1 = the population-mean subject)
    subject_index: -1
    population_seed: 0
    learning_bins: 50
    # node only
    lockstep: false
    seed: 0
    command_timeout_s: 1.0         # lock-step: wall seconds to wait for a command (then a miss, 0 N·m)
    min_subscribers: 0
    wait_for_plan: false
    publish_truth: true
