"""ContactPlan sampled at many times at once agrees with its one-time queries,
and the MPC's contact schedule numbers future placements in order."""

from __future__ import annotations

import numpy as np

from layered_locomotion.centroidal.ocp import contact_schedule
from layered_locomotion.messages import ContactPhase, ContactPlan


def _plan() -> ContactPlan:
    # Gaps between phases (swings), a phase ending exactly where the next starts, and an open last phase.
    bounds = [(0.0, 0.3), (0.45, 0.8), (0.8, 1.1), (1.3, np.inf)]
    phases = tuple(
        ContactPhase(start_time=start, end_time=end, position=np.array([0.1 * i, 0.0, 0.0]))
        for i, (start, end) in enumerate(bounds)
    )
    return ContactPlan(phases={"foot": phases}, corners={"foot": np.zeros((1, 3))})


def test_phase_indices_match_the_scalar_queries():
    plan = _plan()
    times = np.concatenate([np.linspace(-0.2, 2.0, 221), [0.3, 0.45, 0.8, 1.1, 1.3]])
    indices, active = plan.phase_indices("foot", times)
    for t, index, on_ground in zip(times, indices, active):
        assert plan.phases["foot"][index] is plan.current_or_next_phase("foot", t)
        assert bool(on_ground) == plan.is_active("foot", t)
    positions, rotations = plan.placement_arrays("foot")
    np.testing.assert_array_equal(positions[indices], [plan.current_or_next_phase("foot", t).position for t in times])
    assert rotations.shape == (4, 3, 3) and not positions.flags.writeable


def test_contact_schedule_numbers_future_placements_in_order():
    plan = _plan()
    times = 0.2 + 0.1 * np.arange(13)  # 0.2 ... 1.4: on phase 0, swing, phases 1 and 2, swing, phase 3
    _, active = plan.phase_indices("foot", times)
    schedule = contact_schedule(
        plan, "foot", times, time=0.2, active=active.astype(float), position0=np.zeros(3), weight_share=np.ones(12)
    )
    expected = []
    for t, on_ground in zip(times, active):
        phase = plan.current_or_next_phase("foot", t)
        index = plan.phases["foot"].index(phase)
        expected.append(index if on_ground and index > 0 else 0)  # phase 0 is the one it stands on now
    np.testing.assert_array_equal(schedule.placement, expected)
    np.testing.assert_array_equal(schedule.nominal[:, 0], [plan.current_or_next_phase("foot", t).position[0] for t in times])
