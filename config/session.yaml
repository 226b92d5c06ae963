# ROS 2 parameter file of the training_session nodes (also read by the in-process harness).
session_manager:
  ros__parameters:
    profile: short              # short (./run_session.sh's default) | paper (Sec. III-C minutes)
    start_delay_s: 2.0          # real time only; in lock-step the plan starts at t = 0
    target_amplitude_deg: 5.0   # Sec. III-A
    target_width_frac: 0.07     # s.d. of the Gaussian, fraction of the cycle (reading note 15, docs/reading_notes.md)
    target_samples: 200         # must equal impedance_controller.target_samples (config/pi2aan.yaml)
    # Sec. III-C: BSLN 5 min, 1-min breaks, T-1..4 of 10 min, PT 1, 10, 20 min after T-4.
    paper:
      bsln_s: 300.0
      break_s: 60.0
      training_s: 600.0
      n_training: 4
      pt_delays_s: [60.0, 600.0, 1200.0]
      pt_s: 120.0
      ramp_s: 30.0
      bsln_window_s: 60.0
      training_window_frac: 0.9
      pt_window_s: 60.0
    # A few simulated minutes in all, the same shape: what ./run_session.sh runs by default.
    short:
      bsln_s: 60.0
      break_s: 10.0
      training_s: 120.0
      n_training: 4
      pt_delays_s: [10.0, 50.0, 90.0]
      pt_s: 30.0
      ramp_s: 10.0
      bsln_window_s: 30.0
      training_window_frac: 0.9
      pt_window_s: 20.0

session_recorder:
  ros__parameters:
    output_dir: bags            # each session's bag: <output_dir>/<session_name>/
    session_name: ""            # empty = session_<UTC date_time>
    topics: [""]                # [""] or [] = every topic of docs/DESIGN.md
    split_by_bout: true         # one MCAP file per walking bout (BSLN, T-1, ..., PT-3) and the break after it
    split_seconds: 1800.0       # and a new file after this much data in one file (a bound; bouts are shorter)
    chunk_seconds: 1.0          # a chunk is written and fsynced per second of data: a SIGKILL loses about this
    queue_depth: 5000           # reliable subscriptions: as SAMPLE_QOS, 12.5 s at 400 Hz
    discovery_period_s: 0.5
    fsync: true
