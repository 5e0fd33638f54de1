"""Whole-body controllers."""
