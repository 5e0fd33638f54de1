# ergoCub (the paper's humanoid, 57 kg; model under ../shared/robots, run from the
# repository root) walks 12 steps straight ahead on flat ground at 0.2 m/s
# carrying a 6 kg box in front of its chest (unknown to the controllers), pushed
# sideways with 100 N for 0.1 s at t = 4.3 s: walk planner -> stable MPC (4
# corner forces per sole) -> whole-body QP -> MuJoCo. The settings are G1's
# (configs/g1_walk.yaml) but the torso task.
#
#   layered-locomotion run configs/ergocub_walk.yaml --out runs/ergocub_walk
name: ergocub_walk
robot: {kind: model, name: ergocub}
schedule:
  base_rate_hz: 1000
  rates: {planner: 50, mpc: 20, wbc: 200, sim: 1000}   # MPC at the paper's 20 Hz
  duration_s: 12
planner:
  kind: walk
  forward_speed: 0.2
  swing_duration: 0.5
  double_support_s: 0.2
  steps: 12
  start_time: 1.0
  swing_apex: 0.05
  zmp_inset: 0.02      # ZMP 2 cm inside the sole centres: less sway
  step_adjustment: true   # after a push, move the next footsteps where the pendulum goes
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
    # The torso held upright at the walk's heading: the unmodelled box pitches it
    # forward; without this task the walks' angular momentum doubles and the
    # nominal MPC misses a step with the box (docs/experiments.md, "Humanoid walking").
    torso_orientation: {frame: chest}
sim:
  kind: mujoco
scenario:
  # The box in front of the chest, between the forearms.
  payload: {mass: 6.0, body: chest, offset: [0.25, 0.0, -0.15], size: 0.12}
  pushes:
    - {force: [0.0, 100.0, 0.0], start_s: 4.3, duration_s: 0.1, body: root_link}
