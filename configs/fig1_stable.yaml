# Paper Fig. 1, case (a): the reduced model walking with the adaptive stable MPC
# in its documented default configuration (stability constraints over the
# whole horizon, soft, ‖h_ang‖/m <= 0.3).
name: fig1_stable
robot:
  kind: floating_mass
  mass: 56.7
  friction: 0.33
schedule:
  base_rate_hz: 1000
  rates: {planner: 10, mpc: 10, wbc: 1000, sim: 1000}
  duration_s: 30
planner:
  kind: footsteps
  footsteps: builtin:fig1
  com_height: 0.53
mpc:
  kind: stable
  horizon_knots: 12
  knot_dt: 0.1
wbc:
  kind: passthrough
sim:
  kind: centroidal
