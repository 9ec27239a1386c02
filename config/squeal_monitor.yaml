# squeal_monitor parameters: the one configuration of squeal_ros.
# Read by the node (ros2 run squeal_ros squeal_monitor --ros-args --params-file ...),
# by `squeal-ros stability|study|simulate|map|replay|fleet --params-file ...` and by the launch files.
# Every value here is the default declared in squeal_ros/parameters.py (a test checks it). SI units.
/**:
  ros__parameters:
    # Wheel identifier: hardware_id in /diagnostics, wheel column of fleet tables
    wheel_id: "wheel"
    # Vehicle identifier for fleet tables (empty: from the bag's name)
    vehicle_id: ""
    # Wheel modal basis YAML; a bare name is looked up in the package's config/wheels
    wheel_file: "metro_0p85.yaml"
    analysis:
      # Nominal stability analysis: coupled eigenvalues of eq. (10) or the approximate criterion eq. (14) (one of 'coupled', 'approximate')
      method: "coupled"
    contact:
      # Contact from Hertz/Kalker geometry, or from a known creep coefficient (one of 'geometry', 'creep_coefficient')
      model: "geometry"
      # Wheel rolling radius R_xxw in m (within [0.05, 5])
      wheel_rolling_radius_m: 0.425
      # Wheel transverse profile radius R_yyw in m (negative: concave; .inf: straight); default calibrated to alpha_c = 13.2 mrad (within [-inf, inf])
      wheel_transverse_radius_m: -0.6506
      # Rail longitudinal radius R_xxr in m (.inf: straight track) (within [-inf, inf])
      rail_longitudinal_radius_m: .inf
      # Rail head transverse radius R_yyr in m (within [-inf, inf])
      rail_transverse_radius_m: 0.3
      # Young's modulus of wheel and rail steel in Pa (within [1e+09, 1e+12])
      young_modulus_pa: 210000000000.0
      # Poisson ratio of wheel and rail steel (within [0, 0.5])
      poisson_ratio: 0.3
      # Creep coefficient K = G a b C22 in N at contact.reference_load_n (contact.model = creep_coefficient) (within [1000, 1e+10])
      creep_coefficient_n: 7699479.27091403
      # Static penetration delta_s in m at contact.reference_load_n (contact.model = creep_coefficient) (within [1e-07, 0.01])
      static_penetration_m: 5.597267978648544e-05
      # Load in N at which contact.creep_coefficient_n and contact.static_penetration_m hold (both scale as N^(2/3)) (within [1, 1e+07])
      reference_load_n: 45000.0
    friction:
      # Friction coefficient mu_s at zero sliding velocity, eq. (7) (within [0.05, 1])
      mu_s: 0.4
      # Friction slope gamma in s/m (<= 0: velocity weakening), eq. (7) (within [-5, 0])
      gamma_s_per_m: -0.1
    operating:
      # Lateral offset u_y+ of the contact point in m when no lateral_offset input is given (within [-0.05, 0.05])
      lateral_offset_m: 0.0
    inputs:
      alpha:
        # Topic of the alpha input (required); relative names follow the namespace
        topic: "angle_of_attack"
        # Message type of the alpha input
        type: "std_msgs/msg/Float64"
        # Field path of the alpha value in the message, e.g. twist.twist.linear.x
        field: "data"
        # Factor from the message unit to rad (e.g. 0.001 for mrad, 1/3.6 for km/h) (within [-1e+09, 1e+09])
        scale: 1.0
        # Smallest valid alpha in rad; smaller samples are rejected (within [-1e+12, 1e+12])
        min: -0.2
        # Largest valid alpha in rad; larger samples are rejected (within [-1e+12, 1e+12])
        max: 0.2
      speed:
        # Topic of the speed input (required); relative names follow the namespace
        topic: "odom"
        # Message type of the speed input
        type: "nav_msgs/msg/Odometry"
        # Field path of the speed value in the message, e.g. twist.twist.linear.x
        field: "twist.twist.linear.x"
        # Factor from the message unit to m/s (e.g. 0.001 for mrad, 1/3.6 for km/h) (within [-1e+09, 1e+09])
        scale: 1.0
        # Smallest valid speed in m/s; smaller samples are rejected (within [-1e+12, 1e+12])
        min: -60.0
        # Largest valid speed in m/s; larger samples are rejected (within [-1e+12, 1e+12])
        max: 60.0
      load:
        # Topic of the load input (required); relative names follow the namespace
        topic: "wheel_load"
        # Message type of the load input
        type: "geometry_msgs/msg/WrenchStamped"
        # Field path of the load value in the message, e.g. twist.twist.linear.x
        field: "wrench.force.z"
        # Factor from the message unit to N (e.g. 0.001 for mrad, 1/3.6 for km/h) (within [-1e+09, 1e+09])
        scale: 1.0
        # Smallest valid load in N; smaller samples are rejected (within [-1e+12, 1e+12])
        min: 1000.0
        # Largest valid load in N; larger samples are rejected (within [-1e+12, 1e+12])
        max: 300000.0
      lateral_offset:
        # Topic of the lateral_offset input (optional; empty = use the parameter value); relative names follow the namespace
        topic: ""
        # Message type of the lateral_offset input
        type: "std_msgs/msg/Float64"
        # Field path of the lateral_offset value in the message, e.g. twist.twist.linear.x
        field: "data"
        # Factor from the message unit to m (e.g. 0.001 for mrad, 1/3.6 for km/h) (within [-1e+09, 1e+09])
        scale: 1.0
        # Smallest valid lateral_offset in m; smaller samples are rejected (within [-1e+12, 1e+12])
        min: -0.05
        # Largest valid lateral_offset in m; larger samples are rejected (within [-1e+12, 1e+12])
        max: 0.05
      mu_s:
        # Topic of the mu_s input (optional; empty = use the parameter value); relative names follow the namespace
        topic: ""
        # Message type of the mu_s input
        type: "std_msgs/msg/Float64"
        # Field path of the mu_s value in the message, e.g. twist.twist.linear.x
        field: "data"
        # Factor from the message unit to - (e.g. 0.001 for mrad, 1/3.6 for km/h) (within [-1e+09, 1e+09])
        scale: 1.0
        # Smallest valid mu_s in -; smaller samples are rejected (within [-1e+12, 1e+12])
        min: 0.05
        # Largest valid mu_s in -; larger samples are rejected (within [-1e+12, 1e+12])
        max: 1.0
      gamma:
        # Topic of the gamma input (optional; empty = use the parameter value); relative names follow the namespace
        topic: ""
        # Message type of the gamma input
        type: "std_msgs/msg/Float64"
        # Field path of the gamma value in the message, e.g. twist.twist.linear.x
        field: "data"
        # Factor from the message unit to s/m (e.g. 0.001 for mrad, 1/3.6 for km/h) (within [-1e+09, 1e+09])
        scale: 1.0
        # Smallest valid gamma in s/m; smaller samples are rejected (within [-1e+12, 1e+12])
        min: -5.0
        # Largest valid gamma in s/m; larger samples are rejected (within [-1e+12, 1e+12])
        max: 0.0
    monitor:
      # An input older than this (s) makes the assessment STALE (within [0.001, 3600])
      stale_timeout_s: 0.5
      # Below this speed (m/s) the wheel is stationary: risk 0, status OK (within [0, 100])
      stationary_speed_m_s: 0.5
      # Most assessments per second (0: one per input sample) (within [0, 1e+06])
      max_rate_hz: 0.0
    risk:
      # Number of (mu_s, gamma) samples for the risk (0: risk from the nominal result only) (within [0, 65536])
      samples: 256
      # Seed of the scrambled Sobol sample set (within [0, 2.14748e+09])
      seed: 0
      # Stability method for the risk samples (one of 'approximate', 'coupled')
      method: "approximate"
      # Range [low, high] of mu_s for the risk (Table 1) (within [0.05, 1])
      mu_s_range: [0.3, 0.5]
      # Range [low, high] of gamma in s/m for the risk (Table 1) (within [-5, 0])
      gamma_range_s_per_m: [-0.5, -0.05]
    status:
      # Risk at or above which the status turns WARN (within [0, 1])
      warn_on: 0.3
      # Risk below which a WARN status clears (within [0, 1])
      warn_off: 0.2
      # Risk at or above which the status turns ERROR (within [0, 1])
      error_on: 0.7
      # Risk below which an ERROR status falls back to WARN (within [0, 1])
      error_off: 0.6
      # Minimum time (s) a status is held before it may change again (within [0, 3600])
      min_hold_s: 0.5
    diagnostics:
      # Period of /diagnostics messages in s (within [0.01, 3600])
      period_s: 1.0
    validation:
      # Observed-squeal reference topic for replay validation (empty: none)
      topic: ""
      # Message type of the observed-squeal reference (Bool, or Float64 level)
      type: "std_msgs/msg/Bool"
      # Field path of the observed-squeal value
      field: "data"
      # A Float64 level at or above this is observed squeal (Bool: true) (within [-1e+12, 1e+12])
      threshold: 0.5
    position:
      # Position topic for fleet episode tables (NavSatFix or Odometry; empty: none)
      topic: ""
      # Message type of the position topic
      type: "sensor_msgs/msg/NavSatFix"
