"""Centroidal MPC plugins."""
