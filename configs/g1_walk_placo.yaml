# configs/g1_walk.yaml with the CoM reference of placo's walk pattern generator:
# Unitree G1 walks 12 steps straight ahead on flat ground at 0.2 m/s carrying a
# 3 kg box at its hands (unknown to the controllers), pushed sideways with 80 N
# for 0.1 s at t = 4.3 s: placo_walk planner (the walk planner's footsteps and
# swings, placo's LIPM CoM) -> stable MPC -> whole-body QP -> MuJoCo.
#
#   layered-locomotion run configs/g1_walk_placo.yaml --out runs/g1_walk_placo
name: g1_walk_placo
robot: {kind: model, name: g1}
schedule:
  base_rate_hz: 1000
  rates: {planner: 50, mpc: 20, wbc: 200, sim: 1000}   # MPC at the paper's 20 Hz
  duration_s: 12
planner:
  kind: placo_walk
  forward_speed: 0.2
  swing_duration: 0.5
  double_support_s: 0.2
  steps: 12
  start_time: 1.0
  swing_apex: 0.05
  zmp_inset: 0.02      # ZMP 2 cm inside the sole centres: less sway
  knot_dt: 0.05        # placo's pendulum knots: swings, double supports and shifts are whole numbers of them
mpc:
  kind: stable
  soft_constraints: false   # eq. 17 as the paper writes it (no slacks)
  # The converging real-time path (docs/solvers.md): the condensed problem, the
  # dense SQP from the previous solution until converged (at most 20
  # iterations), dense active-set QPs with the constraints' curvature.
  formulation: condensed
  solver: sqp
  sqp: {qp_solver: active_set, hessian: exact, max_iterations: 20, tolerance: 1.0e-3}
  # x, y tracked firmly: with the humanoid defaults (1, 1, 2000) the CoM lags the
  # pendulum's sway and falls inwards in the first single support.
  weights: {force_tangential: 1.0, com: [10000.0, 10000.0, 100000.0]}
  horizon_knots: 12   # 1.2 s, the paper's horizon
  knot_dt: 0.1
  contact_box_lower: [-0.05, -0.05, -0.02]
  contact_box_upper: [0.05, 0.05, 0.02]
wbc:
  kind: whole_body_qp
  contact_ramp_s: 0.05                 # soles load and unload over 50 ms (inside the double support)
  tasks:
    momentum: {linear_weight: 1.0}     # follow the MPC's CoM (posture and swing tasks pull it off)
    swing_foot: {weight: 100.0}
sim:
  kind: mujoco
scenario:
  # The box between the hands (0.2 m ahead of the torso, at the palms' height).
  payload: {mass: 3.0, body: torso_link, offset: [0.2, 0.0, -0.066], size: 0.1}
  pushes:
    - {force: [0.0, 80.0, 0.0], start_s: 4.3, duration_s: 0.1, body: pelvis}
