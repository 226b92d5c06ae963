# ROS 2 parameter file of the live session view (session_view; docs/session_view.md).
session_view:
  ros__parameters:
    address: 127.0.0.1        # 0.0.0.0 serves every interface (the operator's screen on another machine)
    port: 5006                # 0: any free port (the URL is printed at start)
    update_hz: 4.0            # page redraws per second, whatever the sample rate
    window_s: 4.0             # the last seconds the ankle and torque panels show (about 3 strides)
    buffer_samples: 24000     # per-sample ring buffers: 60 s at 400 Hz
    max_points: 5000          # J values and landscapes kept for the history plots
    learner_params: ""        # the learner's parameter files, comma-separated (./run_session.sh: config/pi2aan.yaml and the overlay)
