"""Trajectory planning: contact sequences, footholds and CoM references."""
