"""Time one whole-body QP step, its QP solvers, and placo's DynamicsSolver on the same problems.

    python benchmarks/wbc_step.py --robot aliengo [--steps 300] [--solvers proxsuite piqp ...] [--phases]

The robot stands (stand planner contacts, a constant MPC asking each corner
for its share of the weight) in MuJoCo for ``--settle`` s; then, for
``--steps`` WBC ticks of the closed loop, each step of ``whole_body_qp`` (model
update + QP) is timed, and placo's ``DynamicsSolver`` is given the same state
and contacts (point or planar contacts on the same bodies, CoM, base
orientation, posture tasks, torque limits) and timed on ``update_kinematics`` +
``solve``. Then the recorded states are replayed through a fresh
``whole_body_qp`` per QP solver (``wbc.qp_solver``: ``proxsuite``, the
default, and each solver qpsolvers has installed, or those of ``--solvers``),
each step timed, its torques compared with the default's on the same state.
Prints JSON: median and p95 of each [µs], the ratios (closed loop and
``proxsuite`` replay over placo: the replay, like placo's loop, runs the
states back to back), and per solver the
replay's median / p95 [µs], the largest torque difference to ``proxsuite``
[N m] and the fallbacks; and the solvers' table on stderr. ``--phases``
adds the median time of each phase of the step over the replayed states
(MuJoCo → Pinocchio conversion, Pinocchio terms, contact phases and stance
QP, task references, cost, constraints, QP solve, torques and command),
timed by running the step's own pieces in its order on a fresh controller
(its torques are checked against the step's).
Run from the repository root (ergoCub's model path is relative to it).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np


from layered_locomotion.config.stack import config_from_dict
from layered_locomotion.messages import MpcSolution, SolverStats
from layered_locomotion.scheduler import build_layer


def stack_data(robot: str, *, qp_solver: str = "proxsuite") -> dict:
    return {
        "robot": {"kind": "model", "name": robot},
        "schedule": {"rates": {"planner": 50, "mpc": 50, "wbc": 200, "sim": 1000}},
        "planner": {"kind": "stand"},
        "mpc": {"kind": "stable"},
        "wbc": {"kind": "whole_body_qp", "qp_solver": qp_solver},
        "sim": {"kind": "mujoco"},
    }


def build(robot: str):
    config = config_from_dict(stack_data(robot))
    return tuple(build_layer(config, layer, rng=np.random.default_rng(0)) for layer in ("planner", "wbc", "sim"))


def replay(robot: str, qp_solver: str, initial_state, plan, recorded) -> dict:
    """A fresh controller with ``qp_solver`` stepped through the ``recorded``
    ``(state, tick, time)`` in order: step times [s], torques, fallbacks."""
    wbc = build_layer(config_from_dict(stack_data(robot, qp_solver=qp_solver)), "wbc", rng=np.random.default_rng(0))
    wbc.reset(initial_state=initial_state)
    times, torques = [], []
    for state, tick, now in recorded:
        mpc = constant_mpc(state, wbc, tick)
        began = time.perf_counter()
        command = wbc.step(state, plan, mpc, tick=tick, time=now)
        times.append(time.perf_counter() - began)
        torques.append(command.joint_torques)
    return {"times": times, "torques": np.array(torques), "fallbacks": wbc.fallback_count}


def compare_solvers(robot: str, solvers: list[str], initial_state, plan, recorded, *, timed_from: int) -> dict:
    """Each solver's replay of the same states: step time and torque difference
    to ``proxsuite``, over the steps from ``timed_from`` on."""
    names = ["proxsuite", *(name for name in solvers if name != "proxsuite")]
    runs = {name: replay(robot, name, initial_state, plan, recorded) for name in names}
    reference = runs["proxsuite"]["torques"][timed_from:]
    return {
        name: {
            **stats_us(run["times"][timed_from:]),
            "max_torque_difference_Nm": float(np.abs(run["torques"][timed_from:] - reference).max()),
            "fallbacks": run["fallbacks"],
        }
        for name, run in runs.items()
    }


PHASES = ("conversion", "pinocchio", "stance", "references", "cost", "constraints", "qp_solve", "torques_command")


def phase_breakdown(robot: str, initial_state, plan, recorded, reference_torques, *, timed_from: int) -> dict:
    """Median time [µs] of each phase of ``WholeBodyQp.step`` (its pieces called
    in its order, timed between), and the largest torque difference to the
    step's own ``reference_torques`` [N m] (0: the pieces are the step)."""
    wbc = build_layer(config_from_dict(stack_data(robot)), "wbc", rng=np.random.default_rng(0))
    wbc.reset(initial_state=initial_state)
    clock = time.perf_counter
    samples, torques = [], []
    for state, tick, now in recorded:
        mpc = constant_mpc(state, wbc, tick)
        t0 = clock()
        q, v = wbc.robot.mujoco_to_pinocchio(state.qpos, state.qvel)
        t1 = clock()
        terms = wbc.terms_builder.compute(q, v)
        t2 = clock()
        phases = [plan.contact_plan.active_phase(n, now) for n in wbc.robot.contact_names]
        stance = tuple(n for n, phase in zip(wbc.robot.contact_names, phases) if phase is not None)
        qp = wbc._stance_qp(stance)
        frames_changed = qp.set_contact_frames(tuple(phase for phase in phases if phase is not None))
        t3 = clock()
        references = wbc._references(terms, plan, mpc, qp, tick=tick, time=now)
        for task in wbc.tasks:
            task.follow(references)
        if frames_changed:
            qp.rebuild_fixed_hessian(wbc.fixed_tasks)
        t4 = clock()
        wbc._fill_cost(terms, qp)
        t5 = clock()
        wbc._fill_constraints(terms, qp)
        t6 = clock()
        x, _, _ = qp.solver.solve(qp.problem)
        t7 = clock()
        command = wbc._command(terms, qp, x, tick=tick, contacts_active={})
        t8 = clock()
        samples.append(np.diff([t0, t1, t2, t3, t4, t5, t6, t7, t8]))
        torques.append(command.joint_torques)
    medians = np.median(np.array(samples[timed_from:]), axis=0) * 1e6
    return {
        **{name: float(value) for name, value in zip(PHASES, medians)},
        "sum_us": float(medians.sum()),
        "max_torque_difference_to_step_Nm": float(np.abs(np.array(torques) - reference_torques).max()),
    }


def print_solver_table(robot: str, table: dict) -> None:
    print(f"\n{robot}: QP solvers on the same {next(iter(table.values()))['n']} recorded states", file=sys.stderr)
    print(f"{'qp_solver':<12} {'median [µs]':>12} {'p95 [µs]':>10} {'max |Δτ| [N m]':>15} {'fallbacks':>9}", file=sys.stderr)
    for name, row in table.items():
        print(
            f"{name:<12} {row['median_us']:>12.0f} {row['p95_us']:>10.0f} "
            f"{row['max_torque_difference_Nm']:>15.2e} {row['fallbacks']:>9}",
            file=sys.stderr,
        )


def constant_mpc(state, wbc, tick: int) -> MpcSolution:
    corners = wbc.robot.corners()
    share = 9.81 * wbc.mass / sum(len(c) for c in corners.values())
    n = 10
    return MpcSolution(
        tick=tick,
        knot_dt=0.05,
        corner_forces={k: np.tile([0.0, 0.0, share], (n, len(c), 1)) for k, c in corners.items()},
        contact_positions={k: np.tile(state.contact_positions[k], (n + 1, 1)) for k in corners},
        footholds=dict(state.contact_positions),
        com_position=np.tile(state.centroidal.com_position, (n + 1, 1)),
        com_velocity=np.zeros((n + 1, 3)),
        angular_momentum=np.zeros((n + 1, 3)),
        stats=SolverStats(True, "constant", 0, 0.0),
    )


class PlacoWbc:
    """The same problem in placo (tasks and contacts on the robot's bodies)."""

    def __init__(self, robot_model, plan, state) -> None:
        import placo

        from layered_locomotion.robots.sources import ModelFormat

        path = str(robot_model.model_file.path)
        flags = placo.Flags.mjcf if robot_model.model_file.format is ModelFormat.MJCF else 0
        self.placo = placo
        if robot_model.model_file.format is ModelFormat.URDF:
            # placo does not search package:// URIs: give it the URDF with absolute mesh paths.
            text = Path(path).read_text()
            for folder in robot_model.model_file.package_dirs:
                text = text.replace("package://", str(folder) + "/")
            self.robot = placo.RobotWrapper(path, placo.Flags.ignore_collisions, text)
        else:
            self.robot = placo.RobotWrapper(path, flags)
        self.model = robot_model
        self.solver = placo.DynamicsSolver(self.robot)
        self.solver.mask_fbase(False)
        self.solver.dt = 0.005  # [s], the WBC period (not used: solve(False) does not integrate)
        self.solver.enable_torque_limits(True)
        for name, limit in zip(robot_model.joint_names, robot_model.torque_limits):
            if np.isfinite(limit):
                self.robot.set_torque_limit(name, float(limit))
        self.set_state(state)
        self.robot.update_kinematics()
        for contact in robot_model.description.contacts:
            frame = contact.frame
            corners = np.array(contact.corners)
            if len(corners) == 1:
                task = self.solver.add_position_task(frame, self.robot.get_T_world_frame(frame)[:3, 3])
                task.configure(frame, "hard", 1.0)
                point = self.solver.add_point_contact(task)
                point.mu = robot_model.friction
                point.unilateral = True
            else:
                task = self.solver.add_frame_task(frame, self.robot.get_T_world_frame(frame))
                task.configure(frame, "hard", 1.0, 1.0)
                planar = self.solver.add_planar_contact(task)
                planar.length = float(np.ptp(corners[:, 0]))
                planar.width = float(np.ptp(corners[:, 1]))
                planar.mu = robot_model.friction
        com = self.solver.add_com_task(self.robot.com_world())
        com.configure("com", "soft", 1.0)
        root = robot_model.mj_model.body(int(robot_model.mj_model.jnt_bodyid[0])).name
        base = self.solver.add_orientation_task(root, np.eye(3))
        base.configure("base", "soft", 1.0)
        posture = self.solver.add_joints_task()
        nominal = robot_model.nominal_configuration()[7:] - robot_model.convention._joint_offsets
        posture.set_joints({n: float(v) for n, v in zip(robot_model.joint_names, nominal)})
        posture.configure("posture", "soft", 1e-2)

    def set_state(self, state) -> None:
        q, v = self.model.mujoco_to_pinocchio(state.qpos, state.qvel)
        transform = np.eye(4)
        transform[:3, :3] = self.model.convention.quat_to_matrix(state.qpos[3:7]) if hasattr(
            self.model.convention, "quat_to_matrix"
        ) else _quat_wxyz_to_matrix(state.qpos[3:7])
        transform[:3, 3] = state.qpos[:3]
        self.robot.set_T_world_fbase(transform)
        qd = np.zeros(self.robot.model.nv)
        qd[:6] = v[:6]
        for i, name in enumerate(self.model.joint_names):
            self.robot.set_joint(name, float(q[7 + i]))
            qd[self.robot.get_joint_v_offset(name)] = v[6 + i]
        self.robot.state.qd = qd

    def step(self, state):
        self.set_state(state)
        self.robot.update_kinematics()
        return self.solver.solve(False)


def _quat_wxyz_to_matrix(quat: np.ndarray) -> np.ndarray:
    w, x, y, z = quat / np.linalg.norm(quat)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def stats_us(samples: list[float]) -> dict[str, float]:
    array = np.array(samples) * 1e6
    return {"median_us": float(np.median(array)), "p95_us": float(np.percentile(array, 95)), "n": len(array)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="aliengo")
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--settle", type=float, default=0.2, help="[s] of closed loop before timing")
    parser.add_argument(
        "--solvers", nargs="*", default=None, help="qpsolvers solvers to compare (default: all installed)"
    )
    parser.add_argument("--no-placo", action="store_true", help="skip placo's DynamicsSolver")
    parser.add_argument("--phases", action="store_true", help="time each phase of the step on the replayed states")
    args = parser.parse_args()

    planner, wbc, sim = build(args.robot)
    state = sim.reset()
    planner.reset(initial_state=state)
    wbc.reset(initial_state=state)
    initial_state = state
    plan = planner.step(state, tick=0, time=0.0)
    ratio = sim.period_ticks and wbc.dt / sim.model.opt.timestep
    ratio = int(round(ratio))
    ours, model_update, states, iterations, recorded = [], [], [], [], []
    settle_ticks = int(args.settle / wbc.dt)
    command = None
    for k in range(settle_ticks + args.steps):
        tick = k * ratio
        now = tick * sim.base_dt
        mpc = constant_mpc(state, wbc, tick)
        began = time.perf_counter()
        command = wbc.step(state, plan, mpc, tick=tick, time=now)
        elapsed = time.perf_counter() - began
        recorded.append((state, tick, now))
        if k >= settle_ticks:
            ours.append(elapsed)
            iterations.append(wbc.last_iterations)
            states.append(state)
            q, v = wbc.robot.mujoco_to_pinocchio(state.qpos, state.qvel)
            began = time.perf_counter()
            wbc.terms_builder.compute(q, v)
            model_update.append(time.perf_counter() - began)
        for j in range(ratio):
            state = sim.step(command, tick=tick + j, time=(tick + j) * sim.base_dt)
    result = {
        "robot": args.robot,
        "qp_variables": int(wbc.nv + 3 * sum(len(c) for c in wbc.robot.corners().values())),
        "whole_body_qp": stats_us(ours),
        "model_update_only": stats_us(model_update),
        "proxqp_iterations_median": float(np.median(iterations)),
        "fallbacks": wbc.fallback_count,
        "fell": bool(state.fallen),
    }
    from layered_locomotion.wbc.qp_backends import installed_qpsolvers

    solvers = list(installed_qpsolvers()) if args.solvers is None else args.solvers
    # Every solver replays the whole loop (the settling ticks too, so warm starts
    # match the closed loop's); only the timed ticks count.
    table = compare_solvers(args.robot, solvers, initial_state, plan, recorded, timed_from=settle_ticks)
    result["qp_solvers"] = table
    print_solver_table(args.robot, table)
    if args.phases:
        reference = replay(args.robot, "proxsuite", initial_state, plan, recorded)["torques"]
        result["phases_median_us"] = phase_breakdown(
            args.robot, initial_state, plan, recorded, reference, timed_from=settle_ticks
        )
    if args.no_placo:
        print(json.dumps(result, indent=2))
        return 0
    try:
        # placo prints its model loading to the C-level stdout: send it to stderr, keep stdout JSON.
        sys.stdout.flush()
        saved = os.dup(1)
        os.dup2(2, 1)
        try:
            other = PlacoWbc(wbc.robot, plan, states[0])
        finally:
            sys.stdout.flush()
            os.dup2(saved, 1)
            os.close(saved)
        placo_times, failures = [], 0
        for recorded in states:
            began = time.perf_counter()
            out = other.step(recorded)
            placo_times.append(time.perf_counter() - began)
            failures += int(not out.success)
        result["placo_dynamics_solver"] = {**stats_us(placo_times), "failures": failures}
        placo_median = result["placo_dynamics_solver"]["median_us"]
        result["ratio_median_ours_over_placo"] = result["whole_body_qp"]["median_us"] / placo_median
        # Like for like: placo is timed on the recorded states in a tight loop, as the replay is
        # (the closed loop's MuJoCo steps between WBC ticks leave the caches cold).
        result["ratio_replay_median_over_placo"] = table["proxsuite"]["median_us"] / placo_median
    except Exception as error:  # placo cannot load every model; report, do not crash
        result["placo_dynamics_solver"] = {"error": f"{type(error).__name__}: {error}"}
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
