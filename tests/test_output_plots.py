"""Run plots: torques grouped per limb, the force window, the files written."""

from __future__ import annotations

import numpy as np
import pytest

from layered_locomotion.output import gait_period, gait_window, torque_groups, write_run
from layered_locomotion.robots.limbs import (
    JointGroup,
    joint_groups,
    limb_chains,
    robot_joint_groups,
)
from layered_locomotion.scheduler import RunResult


@pytest.fixture(scope="module")
def robots():
    from layered_locomotion.robots import load_robot

    return {name: load_robot(name) for name in ("aliengo", "g1")}


def _covers_every_joint_once(groups, robot) -> None:
    indices = [index for group in groups for index in group.indices]
    assert sorted(indices) == list(range(len(robot.joint_names)))
    for group in groups:
        assert [robot.joint_names[i] for i in group.indices] == list(group.joints)


def test_limb_chains_split_at_the_base_and_at_branches():
    # 0 universe, 1 base; legs 2-3 and 4-5 on the base; a waist 6-7 that
    # branches into arms 8-9 and 10.
    parents = [0, 0, 1, 2, 1, 4, 1, 6, 7, 8, 7]
    assert limb_chains(parents, root=1) == [[2, 3], [4, 5], [6, 7], [8, 9], [10]]


def test_quadruped_torques_are_grouped_per_leg(robots):
    robot = robots["aliengo"]
    groups = joint_groups(robot)
    assert [g.name for g in groups] == ["FL", "FR", "RL", "RR"]
    for group in groups:
        assert group.contacts == (group.name,)
        assert group.joints == tuple(f"{group.name}_{part}_joint" for part in ("hip", "thigh", "calf"))
    _covers_every_joint_once(groups, robot)


def test_humanoid_torques_are_grouped_per_limb(robots):
    robot = robots["g1"]
    groups = {g.name: g for g in joint_groups(robot)}
    _covers_every_joint_once(groups.values(), robot)
    for side in ("left", "right"):
        leg = groups[f"{side}_foot"]
        assert leg.contacts == (f"{side}_foot",) and len(leg.joints) == 6
        assert all(name.startswith(f"{side}_") for name in leg.joints) and f"{side}_knee_joint" in leg.joints
        arm = groups[f"{side}_wrist_yaw_link"]  # named after the body at its tip
        assert arm.contacts == () and arm.joints[0] == f"{side}_shoulder_pitch_joint" and len(arm.joints) == 7
    assert groups["torso_link"].joints == ("waist_yaw_joint", "waist_roll_joint", "waist_pitch_joint")


def test_robot_without_joints_has_no_groups():
    from layered_locomotion.config.robot import FloatingMassRobot

    assert robot_joint_groups(FloatingMassRobot()) == ()


def test_torque_panels_fall_back_to_one_when_groups_do_not_cover_the_columns():
    groups = (JointGroup("a", ("j0", "j1"), (0, 1), ()), JointGroup("b", ("j2",), (2,), ()))
    assert torque_groups(3, groups) == [("a", [(0, "j0"), (1, "j1")]), ("b", [(2, "j2")])]
    assert torque_groups(4, groups) == [("joints", [(i, f"joint {i}") for i in range(4)])]
    assert torque_groups(2) == [("joints", [(0, "joint 0"), (1, "joint 1")])]


def _stepping_log(*, duration: float = 4.0, period: float = 0.5, dt: float = 1e-3) -> dict[str, np.ndarray]:
    time = np.arange(0.0, duration, dt)
    phase = (time % period) / period
    front = phase < 0.6
    rear = ((phase + 0.5) % 1.0) < 0.6
    front[int(0.1 / dt)] = not front[int(0.1 / dt)]  # a one-tick bounce is not a step
    return {"time": time, "active/front": front, "active/rear": rear}


def test_gait_window_spans_three_measured_periods():
    log = _stepping_log()
    assert gait_period(log) == pytest.approx(0.5, abs=2e-3)
    window = gait_window(log)
    assert window.stop == pytest.approx(log["time"][-1])
    assert window.stop - window.start == pytest.approx(1.5, abs=6e-3)
    assert "3 gait periods" in window.label


def test_gait_window_without_steps_is_the_last_seconds():
    time = np.arange(0.0, 5.0, 1e-3)
    log = {"time": time, "active/left": np.ones_like(time, dtype=bool)}
    assert gait_period(log) is None
    window = gait_window(log, fallback_s=2.0)
    assert (window.start, window.stop) == pytest.approx((time[-1] - 2.0, time[-1]))
    short = gait_window({"time": time[:500], "active/left": log["active/left"][:500]})
    assert short.start == 0.0  # never before the run's start


def test_write_run_writes_the_whole_run_and_the_window(tmp_path):
    log = _stepping_log(duration=2.0)
    rows = len(log["time"])
    for name in ("front", "rear"):
        force = np.zeros((rows, 3))
        force[log[f"active/{name}"], 2] = 100.0
        log[f"force/{name}"] = force
        log[f"force_desired/{name}"] = force.copy()
    log.update(
        com=np.zeros((rows, 3)), com_reference=np.zeros((rows, 3)), angular_momentum=np.zeros((rows, 3)),
        joint_torques=np.ones((rows, 3)),
    )
    groups = (JointGroup("front", ("knee",), (0,), ("front",)), JointGroup("rear", ("hip", "knee"), (1, 2), ("rear",)))
    result = RunResult(
        success=True, completed=True, fell=False, error=None, ticks_run=rows, sim_time_s=2.0, wall_time_s=1.0,
        call_counts={}, fallbacks={}, solve_times_s={}, log=log,
    )
    write_run(tmp_path, result, {"success": True}, title="demo.yaml — stable", joint_groups=groups)
    for name in ("com.png", "forces.png", "forces_window.png", "torques.png"):
        assert (tmp_path / name).stat().st_size > 1000
