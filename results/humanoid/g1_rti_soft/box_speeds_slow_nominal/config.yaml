name: g1_walk_box_speeds_slow_nominal
robot:
  kind: model
  name: g1
schedule:
  base_rate_hz: 1000.0
  rates:
    planner: 50.0
    mpc: 20.0
    wbc: 200.0
    sim: 1000.0
  periods: {}
  delay_ticks:
    planner: 0
    mpc: 0
    wbc: 0
  duration_s: 12.0
  real_time: false
  seed: 0
  parallel: []
planner:
  kind: walk
  forward_speed: 0.13999999999999999
  yaw_rate: 0.0
  footsteps: null
  swing_duration: 0.5
  double_support_s: 0.2
  steps: 12
  first_swing: right
  start_time: 1.0
  shift_s: 0.6
  swing_apex: 0.05
  zmp_inset: 0.02
  com_height: null
  max_step_length: 0.4
  max_step_yaw: 0.4
  step_adjustment: true
  adjustment_threshold: 0.03
  max_adjustment: 0.15
  min_step_width: 0.15
  adjustment_deadline_s: 0.1
mpc:
  kind: nominal
  horizon_knots: 12
  knot_dt: 0.1
  friction: null
  contact_box_lower:
  - -0.05
  - -0.05
  - -0.02
  contact_box_upper:
  - 0.05
  - 0.05
  - 0.02
  weights:
    com:
    - 10000.0
    - 10000.0
    - 100000.0
    angular_momentum: 1000.0
    contact_position: 1000.0
    force_symmetry: 10.0
    force_rate:
    - 10.0
    - 10.0
    - 10.0
    force: 10.0
    force_tangential: 1.0
    orientation:
    - 1000.0
    - 1000.0
    - 100.0
    angular_velocity:
    - 10.0
    - 10.0
    - 10.0
  solver: sqp_rti
  solver_options: {}
  sqp:
    max_iterations: 1
    tolerance: 1.0e-06
    hessian: gauss_newton
    regularization: 1.0e-06
    qp_solver: piqp
    qp_options: {}
    require_convergence: false
    jit: false
    line_search: true
    line_search_backtracks: 6
    restore_feasibility: true
    stationarity_tolerance: 1.0e-06
  warm_start: true
  formulation: knots
  max_placements: 2
  model: centroidal
  feasibility_tolerance: 1.0e-06
  k1:
  - 0.1
  - 0.1
  - 0.1
  k2:
  - 0.5
  - 0.5
  - 0.5
wbc:
  kind: whole_body_qp
  tasks:
    contact_force:
      normal_weight: 0.001
      tangential_weight: 0.0
      tangential_regularization: 0.0001
    momentum:
      linear_weight: 1.0
      angular_weight: 0.01
      com_kp: 50.0
      com_kd: 14.0
      angular_momentum_kd: 10.0
    base_orientation:
      weight: 10.0
      kp: 100.0
      kd: 20.0
    torso_orientation: null
    swing_foot:
      weight: 100.0
      kp: 400.0
      kd: 40.0
    posture:
      weight: 0.1
      kp: 50.0
      kd: 14.0
    regularization:
      weight: 1.0e-06
  held_contacts:
    kp: 0.0
    kd: 20.0
  friction_scale: 0.7
  min_normal_force: 0.0
  max_normal_force: 2000.0
  contact_ramp_s: 0.05
  contact_ramp_force: null
  torque_limit_scale: 1.0
  joint_references: true
  qp_solver: proxsuite
  qp_solver_options: {}
  max_iterations: 1000
  eps_abs: 1.0e-06
sim:
  kind: mujoco
  joint_pd: true
  pd_gain_scale: 1.0
  initial_base_position: null
  initial_base_rpy:
  - 0.0
  - 0.0
  - 0.0
  fall_on_contact: true
  fall_height_fraction: 0.5
  integrator: implicitfast
  video_path: null
  video_fps: 30.0
scenario:
  com_force:
  - 0.0
  - 0.0
  - 0.0
  com_force_start_s: 0.0
  pushes: []
  payload:
    mass: 3.0
    offset:
    - 0.2
    - 0.0
    - -0.066
    body: torso_link
    size: 0.1
    growth: null
  terrain:
    kind: flat
  ground:
    friction: null
  faults:
    mpc_failure_probability: 0.0
    wbc_failure_probability: 0.0
    mpc_latency_ticks: 0
    measurement_nan_probability: 0.0
    measurement_noise:
      com_position: 0.0
      com_velocity: 0.0
      angular_momentum: 0.0
      joint_position: 0.0
      joint_velocity: 0.0
