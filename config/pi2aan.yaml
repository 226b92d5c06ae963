# PI²-AAN learner and impedance force field (ROS 2 parameter file).
# Defaults are Sec. III-D of the paper; where it is silent, the reading notes (docs/reading_notes.md).
# Floats are written with a decimal point (ROS 2 refuses 2 for a double).
# The values both nodes must agree on live under /**, so the impedance node
# evaluates exactly the landscape the learner shapes.
/**:
  ros__parameters:
    P: 10                     # kernels of the landscape (4)
    N: 10                     # phase segments of a roll-out and of a stride policy
    mu: 5.0                   # kernel width of (5) [1/rad^2]
    g_max: 2.0                # cap of w and |g| [1/deg] (reading note 11)
    kernel_distance: plain    # phi - phi_i of (5): plain (paper) | circular (reading note 4)
    deadband_deg: 1.0         # theta_db of (3): the field's dead-band, and the cost's with cost_error: deadband

pi2aan_learner:
  ros__parameters:
    learner: pi2aan           # pi2aan | stride_level | ilc | fixed | none
    seed: 0
    w_init: 0.0               # flat initial landscape [1/deg]
    K: 4                      # exploration strides per update
    M: 4                      # epochs per mode decision (14)
    sigma: 0.03               # exploration noise std [1/deg]
    gamma: 0.992              # per-stride decay of sigma since the last mode change (reading note 5)
    noise_per_segment: true   # eps drawn per stride and segment (reading note 5)
    sigma_decay: update       # update: sigma^2 * gamma^updates (Algorithm 1) | stride: sigma * gamma^strides (reading note 5)
    cost_error: deadband      # error of (7) and (13): deadband (3), as the symbols say | raw (2) (reading note 2)
    cost_gain: applied        # g of (7): applied, max(g, 0) (reading notes 9, 11) | signed draw
    segment_cost_frame: stride     # errors of (7): stride, the completed stride normalised between its heel strikes | real_time, theta_d(phi_hat) vs theta_m (reading note 19)
    epoch_cost_frame: stride       # J of (13): the same choice (reading note 19)
    rho: 0.1                  # R = rho * I (reading note 7)
    h: 10.0                   # (9) (reading note 7)
    weighting: paper          # (11): paper (N - n) | theodorou (N - n + 1) (reading note 8)
    beta_u_deg: 1.5
    beta_l_deg: 0.5
    J_init_deg: 2.5
    lambda_intervention: [80.0, 5.0]
    lambda_compliance: [5.0, 80.0]
    fixed_g: 0.5              # the 'fixed' comparison learner [1/deg]
    ilc_forgetting: 0.8       # the 'ilc' comparison learner (Emken et al. 2007)
    ilc_gain: 0.05            # [1/deg^2]
    ilc_deadband_deg: 1.0

impedance_controller:
  ros__parameters:
    tau_max_nm: 5.0
    target_samples: 200
