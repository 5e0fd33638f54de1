# aliengo standing on flat ground: stand planner -> stable MPC -> whole-body QP -> MuJoCo,
# with a 50 N lateral push on the base for 0.2 s at t = 5 s.
name: aliengo_stand
robot: {kind: model, name: aliengo}
schedule:
  base_rate_hz: 1000
  rates: {planner: 50, mpc: 50, wbc: 200, sim: 1000}
  duration_s: 10
planner:
  kind: stand
mpc:
  kind: stable
  # Real-time iteration (one SQP step per call, PIQP QPs): ~9 ms per solve here.
  solver: sqp_rti
  # The cost leaves internal forces between contacts free; a small weight on
  # tangential forces makes them unique, so MuJoCo's forces match the MPC's.
  weights: {force_tangential: 1.0}
  horizon_knots: 10
  knot_dt: 0.05
  # Measured feet sit a little into MuJoCo's soft floor: allow height deviations, or
  # the MPC's first contact location (fixed to the measurement) leaves the box.
  contact_box_lower: [-0.05, -0.05, -0.02]
  contact_box_upper: [0.05, 0.05, 0.02]
wbc:
  kind: whole_body_qp
sim:
  kind: mujoco
scenario:
  pushes:
    - {force: [0.0, 50.0, 0.0], start_s: 5.0, duration_s: 0.2, body: base}
