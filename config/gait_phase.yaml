# Gait-phase estimator (src/gait_phase): adaptive oscillators + heel-strike correction + strides.
# A ROS 2 parameter file: phase_estimator --ros-args --params-file config/gait_phase.yaml
# and PhaseEstimatorConfig.from_params_file('config/gait_phase.yaml') read the same values.
# Defaults tuned on the synthetic walker of tests/gait_phase (docs/gait_phase.md).
phase_estimator:
  ros__parameters:
    # rate of /orthosis/joint_states; the oscillators integrate with step 1/rate [Hz], in (0.0, 1000.0]
    sample_rate_hz: 100.0
    # number of oscillators (harmonics i = 1..n of the gait frequency), in [1, 10]
    harmonics: 5
    # phase coupling gain of each oscillator [1/s], in (0.0, 1000.0]
    nu_phi: 10.0
    # frequency learning gain [rad/s^2], in (0.0, 1000.0]
    nu_omega: 8.0
    # amplitude and offset learning gain [1/s], in (0.0, 1000.0]
    eta: 1.0
    # oscillator frequency at (re)start [Hz], in [0.05, 5.0]
    initial_frequency_hz: 0.9
    # lowest frequency the oscillator may learn [Hz], in [0.01, 5.0]
    min_frequency_hz: 0.3
    # highest frequency the oscillator may learn [Hz], in [0.05, 10.0]
    max_frequency_hz: 2.5
    # floor of the summed oscillator amplitude; below it the gait counts as absent [rad], in (0.0, 1.0]
    amplitude_floor_rad: 0.02
    # largest phase correction applied in one sample (bounds the jump in phi) [rad], in (0.0, 0.5]
    max_correction_per_sample_rad: 0.01
    # time constant with which a measured heel-strike phase error is removed (0 = rate limit only) [s], in [0.0, 10.0]
    correction_time_s: 0.1
    # what phi is: the heel-strike timing, continued at the oscillator's pace across a missed heel strike
    # (hybrid, chosen on real walking: docs/gait_phase.md) | heel_strike (the timing alone) | oscillator (the paper)
    phase_source: hybrid
    # the oscillator is restarted at the median heel-strike interval when its period is off by more than this
    # factor at two heel strikes in a row (a lock at 2x or 0.5x the gait frequency) [1], in [1.05, 10.0]
    harmonic_lock_ratio: 1.5
    # once converged, the fraction of a heel strike's phase error that is corrected (the oscillator itself removes stride-to-stride jitter; 1 = all of it) [1], in (0.0, 1.0]
    correction_gain: 0.3
    # a heel strike closer than this fraction of the gait period to the last accepted one is spurious [1], in [0.0, 0.95]
    refractory_fraction: 0.5
    # once converged, a single heel strike whose phase error exceeds this is ignored [rad], in (0.0, 3.141592653589793]
    outlier_phase_error_rad: 0.8
    # consecutive heel strikes within the tolerances below that make the estimator converged, in [1, 50]
    convergence_heel_strikes: 2
    # consecutive heel strikes outside the tolerances below that end convergence, in [1, 50]
    divergence_heel_strikes: 2
    # largest phase error at a heel strike that counts towards convergence [rad], in (0.0, 3.141592653589793]
    convergence_phase_error_rad: 0.2
    # smallest phase error at a heel strike that counts towards losing convergence (at least convergence_phase_error_rad) [rad], in (0.0, 3.141592653589793]
    divergence_phase_error_rad: 0.35
    # largest RMS oscillator residual over a period, relative to the summed amplitude, that counts towards convergence [1], in (0.0, 10.0]
    convergence_fit_tolerance: 0.1
    # largest relative difference between 2*pi/omega and the heel-strike interval [1], in (0.0, 1.0]
    convergence_period_tolerance: 0.1
    # convergence is lost after this many gait periods without an accepted heel strike [1], in [1.0, 100.0]
    heel_strike_timeout_periods: 4.0
    # number of past stride durations in the running median, in [1, 200]
    median_window: 9
    # past strides needed before any stride can be valid, in [1, 200]
    min_median_strides: 3
    # a valid stride lasts at least this fraction of the running median [1], in (0.0, 1.0]
    stride_min_ratio: 0.7
    # a valid stride lasts at most this multiple of the running median [1], in [1.0, 10.0]
    stride_max_ratio: 1.3
