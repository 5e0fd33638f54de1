"""Fakes and checks for unit-testing one layer with the others faked.

Plugin authors can reuse these: :mod:`layered_locomotion.testing.fakes` has
recording fake layers, :mod:`layered_locomotion.testing.checks` has checks of
MPC solutions (friction cones, contact boxes).
"""
