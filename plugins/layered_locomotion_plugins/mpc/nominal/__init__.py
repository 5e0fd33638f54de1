"""The nominal centroidal MPC (Romualdi et al., ICRA 2022)."""
