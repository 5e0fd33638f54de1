"""Foothold selection: the decision kept per placement, and the one-level shortcut."""

from __future__ import annotations

import numpy as np
import pytest

from layered_locomotion.planning.footholds import FootholdSelector, GroundHeights
from layered_locomotion.terrain import TerrainHeight

RISE = 0.08
EDGE = 0.5  # a step up at x = 0.5 (0.6 m deep, 2 m wide)
HIP_ABOVE = 0.38


def step_terrain() -> TerrainHeight:
    return TerrainHeight([(np.array([EDGE + 0.3, 0.0, RISE / 2]), np.array([0.3, 1.0, RISE / 2]), 0.0)])


def selector(*, reuse_tolerance: float) -> FootholdSelector:
    return FootholdSelector(
        step_terrain(), flat_radius=0.06, level_tolerance=0.01, thigh_length=0.25, calf_length=0.25,
        leg_clearance=0.04, max_shift=0.15, reuse_tolerance=reuse_tolerance,
    )


def hip_over(xy, *, ground: float = 0.0) -> np.ndarray:
    return np.array([xy[0], xy[1], ground + HIP_ABOVE])


def select(chooser: FootholdSelector, nominal, *, hip=None, touchdown: float = 1.0, latch: bool = False):
    nominal = np.asarray(nominal, float)
    hip = hip_over(nominal) if hip is None else hip
    return chooser.select("FL", touchdown, nominal, 0.0, foot_height=0.02, hip=hip, latch=latch)


def test_a_foothold_near_an_edge_is_moved_off_it_and_the_shift_kept_within_the_tolerance():
    chooser = selector(reuse_tolerance=0.005)
    nominal = np.array([EDGE - 0.01, 0.1])  # just before the riser: not level
    first = select(chooser, nominal)
    assert chooser.decisions_made == 1
    assert abs(first[0] - EDGE) > 0.06 - 1e-9 and first[1] == pytest.approx(0.1)  # off the edge by flat_radius
    moved = nominal + [0.003, -0.002]
    again = select(chooser, moved, hip=hip_over(nominal))
    assert chooser.decisions_made == 1  # within the tolerance: no new search
    np.testing.assert_allclose(again, moved + (first - nominal), atol=1e-12)  # the same shift, on the new nominal
    far = nominal + [0.02, 0.0]
    select(chooser, far, hip=hip_over(nominal))
    assert chooser.decisions_made == 2  # the nominal point moved beyond it: searched again
    select(chooser, far, hip=hip_over(nominal) + [0.0, 0.0, -0.01])
    assert chooser.decisions_made == 3  # the hip came down 1 cm: searched again
    select(chooser, far, hip=hip_over(nominal) + [0.0, 0.0, -0.01], touchdown=1.5)
    assert chooser.decisions_made == 4  # another placement: its own decision
    hip = hip_over(nominal) + [0.0, 0.0, -0.01]
    chooser.select("FL", 1.5, far, 0.004, foot_height=0.02, hip=hip)
    assert chooser.decisions_made == 4  # turned by 0.004 rad: within the tolerance
    chooser.select("FL", 1.5, far, 0.01, foot_height=0.02, hip=hip)
    assert chooser.decisions_made == 5  # by 0.01 rad: searched again
    chooser.select("FL", 1.5, far, 0.01, foot_height=0.03, hip=hip)
    assert chooser.decisions_made == 6  # another foot height


def test_the_latched_level_invalidates_the_decision():
    chooser = selector(reuse_tolerance=0.005)
    nominal = np.array([EDGE - 0.2, 0.1])
    select(chooser, nominal, latch=False)
    select(chooser, nominal, latch=True)  # the same inputs: reused, and the level latched from it
    assert chooser.decisions_made == 1
    select(chooser, nominal, latch=True)  # the level is now an input: decided again
    assert chooser.decisions_made == 2
    select(chooser, nominal, latch=True)
    assert chooser.decisions_made == 2


def test_forget_before_drops_past_placements():
    chooser = selector(reuse_tolerance=0.005)
    nominal = np.array([EDGE - 0.01, 0.1])
    for _ in range(2):  # decided, then decided again with the latched level
        select(chooser, nominal, touchdown=1.0, latch=True)
        select(chooser, nominal, touchdown=2.0, latch=True)
    assert chooser.decisions_made == 4
    chooser.forget_before(1.5)
    select(chooser, nominal, touchdown=1.0, latch=True)
    select(chooser, nominal, touchdown=2.0, latch=True)
    assert chooser.decisions_made == 5  # 1.0 s forgotten (decision and level): decided again; 2.0 s kept


def test_without_tolerance_every_input_change_is_a_new_search_and_the_same_as_a_fresh_one():
    rng = np.random.default_rng(1)
    kept = selector(reuse_tolerance=0.0)
    for k in range(60):
        nominal = np.array([EDGE + rng.uniform(-0.25, 0.25), rng.uniform(-0.1, 0.1)])
        hip = hip_over(nominal + [rng.uniform(-0.05, 0.05), 0.0], ground=RISE * rng.uniform())
        fresh = selector(reuse_tolerance=0.0)
        expected = select(fresh, nominal, hip=hip)
        assert np.array_equal(select(kept, nominal, hip=hip), expected)
        assert kept.decisions_made == k + 1


def test_the_one_level_shortcut_never_accepts_a_foothold_the_full_test_rejects():
    rng = np.random.default_rng(2)
    chooser = selector(reuse_tolerance=0.0)
    accepted = 0
    for _ in range(400):
        xy = np.array([EDGE + rng.uniform(-0.5, 0.7), rng.uniform(-1.2, 1.2)])
        ground = float(chooser.heights(xy[:1], xy[1:])[0])
        hip = np.array([xy[0] + rng.uniform(-0.15, 0.15), xy[1], ground + rng.uniform(0.2, 0.5)])
        shortcut = chooser._valid_on_one_level(xy, foot_height=0.02, hip=hip, heading=0.0, level=None)
        full = bool(chooser.valid_many(xy[None], foot_height=0.02, hip=hip, heading=0.0)[0])
        assert full or not shortcut
        accepted += shortcut
    assert accepted > 50  # it settles many of them


def test_uniform_ground_rectangles():
    heights = GroundHeights(step_terrain())
    assert heights.uniform(np.array([0.0, 0.0]), np.array([0.4, 0.2]))  # before the step
    assert heights.uniform(np.array([0.6, 0.0]), np.array([1.0, 0.2]))  # on it
    assert not heights.uniform(np.array([0.45, 0.0]), np.array([0.55, 0.2]))  # across its edge
    assert not heights.uniform(np.array([0.6, 0.9]), np.array([0.8, 1.1]))  # across its side
    assert not heights.uniform(np.array([0.0, 0.0]), np.array([EDGE, 0.2]))  # touching the edge


def test_a_leg_test_from_several_hips_holds_for_each():
    chooser = selector(reuse_tolerance=0.0)
    xy = np.array([[EDGE + 0.08, 0.1], [EDGE + 0.12, 0.1], [EDGE + 0.2, 0.1]])  # on the step, past its edge
    expected = np.array([EDGE + 0.03, 0.1, 0.3])  # a low hip behind the foot, climbing
    lagging = expected + [-0.08, 0.0, -0.03]
    one = chooser.valid_many(xy, foot_height=0.02, hip=expected, heading=0.0)
    other = chooser.valid_many(xy, foot_height=0.02, hip=lagging, heading=0.0)
    both = chooser.valid_many(xy, foot_height=0.02, hip=np.stack([expected, lagging]), heading=0.0)
    np.testing.assert_array_equal(both, one & other)
    assert one[0] and not other[0]  # the lagging hip's calf comes down on the edge behind the foot
    for k, point in enumerate(xy):
        assert chooser._valid_on_one_level(point, foot_height=0.02, hip=np.stack([expected, lagging]), heading=0.0,
                                           level=None) <= both[k]
