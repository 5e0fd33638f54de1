"""Centroidal dynamics (one definition for NumPy and CasADi), friction cones,
and the shared centroidal optimal-control problem used by the MPC plugins."""
