"""The adaptive, stable centroidal MPC (Elobaid et al., RA-L 2025)."""
