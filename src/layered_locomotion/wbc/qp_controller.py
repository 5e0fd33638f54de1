"""Whole-body QP controller: task-space inverse dynamics with ProxSuite.

Variables ``x = [v̇, f]``: accelerations (Pinocchio ``v`` convention) and the
world-frame force at every corner of every stance contact. Hard constraints:

* floating-base dynamics: ``M_b v̇ + h_b = Σ J_kᵀ[b] f_k`` (the 6 unactuated rows);
* stance contacts held: ``J v̇ + J̇ v = −Kd ẋ − Kp e`` (3 rows for a point foot,
  6 for a flat foot with several corners);
* per corner: linearised friction pyramid ``|f_t| ≤ friction_scale μ f_n`` and
  ``f_min ≤ f_n ≤ f_max`` (normal and tangents of the planned contact frame);
* torque limits on ``τ = M_j v̇ + h_j − Σ J_kᵀ[j] f_k``.

Tasks (weighted least squares, :mod:`.qp_tasks`): the MPC's corner forces of
the knot in effect, centroidal momentum rate towards the MPC's predicted CoM,
velocity and angular momentum, base orientation (upright, initial yaw),
swing-foot trajectories from the plan, nominal posture.

One persistent ``proxsuite.proxqp.dense.QP`` per stance set (its size depends
on it) is warm-started from its previous solution and updated with
``update_preconditioner=False``.

Fallback (counted in :attr:`WholeBodyQp.fallback_count`): when the QP does not
report ``PROXQP_SOLVED`` (or fails), the command is the last successful torques
(on the first tick: the joint rows of the generalised gravity ``g(q)``) with
joint references at the nominal posture and zero velocity, so the simulator's
joint PD holds the robot in its nominal posture.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import proxsuite

from layered_locomotion.centroidal.friction import linearized_cone
from layered_locomotion.config.layer import BuildContext
from layered_locomotion.config.robot import ModelRobot
from layered_locomotion.exceptions import ConfigError
from layered_locomotion.interfaces.wbc import WholeBodyController
from layered_locomotion.messages import GRAVITY, MpcSolution, PlannerOutput, RobotState, WbcCommand
from layered_locomotion.planning.stand_planner import yaw_only
from layered_locomotion.wbc.qp_config import WholeBodyQpConfig
from layered_locomotion.wbc.qp_model import RobotTerms, RobotTermsBuilder
from layered_locomotion.wbc.qp_tasks import (
    BaseOrientationTask,
    ContactForceTask,
    MomentumTask,
    PostureTask,
    RegularizationTask,
    SwingFootTask,
    VariableLayout,
)

_UNLIMITED_TORQUE = 1e4  # [N m] stands for "no limit": finite, moderate bounds keep ProxQP well scaled


class QpProblem:
    """The constraint and cost matrices of one solve (Pinocchio units)."""

    def __init__(self, layout: VariableLayout) -> None:
        self.layout = layout
        self.hessian = np.zeros((layout.size, layout.size))
        self.gradient = np.zeros(layout.size)
        self.eq_matrix = np.zeros((0, layout.size))
        self.eq_vector = np.zeros(0)
        self.in_matrix = np.zeros((0, layout.size))
        self.in_lower = np.zeros(0)
        self.in_upper = np.zeros(0)


class PersistentQp:
    """A ProxQP dense solver kept across calls for problems of one size."""

    def __init__(self, n: int, n_eq: int, n_in: int, *, max_iterations: int, eps_abs: float) -> None:
        self.qp = proxsuite.proxqp.dense.QP(n, n_eq, n_in)
        self.qp.settings.eps_abs = eps_abs
        self.qp.settings.max_iter = max_iterations
        self.qp.settings.verbose = False
        self.initialized = False

    def solve(self, problem: QpProblem) -> tuple[np.ndarray | None, str, int]:
        """``(x, status, iterations)``; ``x`` is ``None`` unless solved.

        A warm-started update keeps the old preconditioner; when the problem has
        changed enough for that solve to fail (ProxQP then sometimes reports a
        spurious primal infeasibility), it is solved once more from scratch with
        a fresh preconditioner before reporting a failure.
        """
        args = (
            problem.hessian,
            problem.gradient,
            problem.eq_matrix,
            problem.eq_vector,
            problem.in_matrix,
            problem.in_lower,
            problem.in_upper,
        )
        iterations = 0
        if self.initialized:
            self.qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            self.qp.update(*args, update_preconditioner=False)
            x, status, iterations = self._run()
            if x is not None:
                return x, status, iterations
        self.qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.NO_INITIAL_GUESS
        self.qp.init(*args)
        x, status, more = self._run()
        self.initialized = x is not None  # never warm-start from a failed iterate
        return x, status, iterations + more

    def _run(self) -> tuple[np.ndarray | None, str, int]:
        self.qp.solve()
        info = self.qp.results.info
        status = str(info.status).split(".")[-1]
        x = np.array(self.qp.results.x)
        if info.status != proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED or not np.all(np.isfinite(x)):
            return None, status, int(info.iter)
        return x, status, int(info.iter)


class WholeBodyQp(WholeBodyController):
    """Task-space inverse dynamics for a ``robot: {kind: model}`` (see module doc).

    Attributes:
        fallback_count: QP failures handled by the fallback command.
        last_status: ProxQP status of the last solve.
        last_forces: contact name -> corner forces of the last solution [N], (n, 3).
        last_accelerations: ``v̇`` of the last solution (Pinocchio convention).
    """

    def __init__(self, config: WholeBodyQpConfig, context: BuildContext) -> None:
        if not isinstance(context.robot, ModelRobot):
            raise ConfigError(
                f"the whole_body_qp controller needs robot kind 'model', got {context.robot.kind!r}",
                path="robot.kind",
            )
        self.config = config
        self.robot = context.robot.robot_model()
        self.base_dt = context.base_dt
        self.dt = context.layer_dt
        robot = self.robot
        self.nv = robot.nv
        self.mass = robot.mass
        self.mu = robot.friction * config.friction_scale
        limits = robot.torque_limits * config.torque_limit_scale
        self.torque_limits = np.where(np.isfinite(limits), limits, _UNLIMITED_TORQUE)
        self.terms_builder = RobotTermsBuilder(robot)
        nominal_qpos = robot.nominal_configuration()
        self.nominal_joint_positions = nominal_qpos[7:].copy()  # MuJoCo convention, for the fallback
        nominal_q, _ = robot.mujoco_to_pinocchio(nominal_qpos, np.zeros(robot.nv))
        self.joint_offsets = nominal_qpos[7:] - nominal_q[7:]
        self.corner_counts = {name: len(c) for name, c in zip(robot.contact_names, robot.contact_corners)}
        weights, gains = config.weights, config.gains
        self.force_task = ContactForceTask(
            normal_weight=weights.force_normal,
            tangential_weight=weights.force_tangential,
            tangential_regularization=weights.force_tangential_regularization,
        )
        self.momentum_task = MomentumTask(
            weight=1.0,
            axes_weights=np.array([weights.momentum_linear] * 3 + [weights.momentum_angular] * 3),
        )
        self.base_task = BaseOrientationTask(weight=weights.base_orientation, kp=gains.base_kp, kd=gains.base_kd)
        self.swing_task = SwingFootTask(weight=weights.swing, kp=gains.swing_kp, kd=gains.swing_kd)
        self.posture_task = PostureTask(
            weight=weights.posture, kp=gains.posture_kp, kd=gains.posture_kd, nominal=nominal_q[7:]
        )
        self.tasks = [
            self.force_task,
            self.momentum_task,
            self.base_task,
            self.swing_task,
            self.posture_task,
            RegularizationTask(weight=weights.regularization),
        ]
        self.fallback_count = 0
        self._solvers: dict[tuple[str, ...], PersistentQp] = {}
        self._previous_torques: np.ndarray | None = None
        self.last_status = "not run"
        self.last_iterations = 0
        self.last_forces: dict[str, np.ndarray] = {}
        self.last_accelerations = np.zeros(self.nv)

    # ------------------------------------------------------------------ layer

    def reset(self, *, initial_state: RobotState) -> None:
        self.fallback_count = 0
        self._solvers.clear()
        self._previous_torques = None
        if initial_state.qpos is None:
            raise ConfigError("the whole_body_qp controller needs a full-body state (qpos)", path="sim")
        q, _ = self.robot.mujoco_to_pinocchio(initial_state.qpos, initial_state.qvel)
        terms = self.terms_builder.compute(q, np.zeros(self.nv))
        self.base_task.reference = yaw_only(terms.base_rotation)

    def step(
        self, state: RobotState, plan: PlannerOutput, mpc: MpcSolution, *, tick: int, time: float
    ) -> WbcCommand:
        if state.qpos is None or state.qvel is None:
            raise ConfigError("the whole_body_qp controller needs a full-body state (qpos, qvel)", path="sim")
        q, v = self.robot.mujoco_to_pinocchio(state.qpos, state.qvel)
        terms = self.terms_builder.compute(q, v)
        contact_plan = plan.contact_plan
        stance = tuple(n for n in self.robot.contact_names if contact_plan.is_active(n, time))
        layout = VariableLayout(nv=self.nv, stance=stance, corner_counts=tuple(self.corner_counts[n] for n in stance))
        self._set_references(terms, plan, mpc, stance=stance, tick=tick, time=time)
        problem = self._build(terms, plan, layout, time=time)
        solver = self._solver(layout, problem)
        try:
            x, status, iterations = solver.solve(problem)
        except Exception as error:  # ProxSuite raises ValueError/RuntimeError on bad input
            x, status, iterations = None, f"error: {error}", 0
            solver.initialized = False
        self.last_status, self.last_iterations = status, iterations
        contacts_active = {n: n in stance for n in self.robot.contact_names}
        if x is None:
            return self._fallback(terms, tick=tick, contacts_active=contacts_active)
        accelerations = x[: self.nv]
        forces = x[self.nv :]
        torques = self._torques(terms, layout, accelerations, forces)
        self.last_accelerations = accelerations
        self.last_forces = {n: x[layout.force_slice(n)].reshape(-1, 3) for n in stance}
        self._previous_torques = torques
        command = WbcCommand(tick=tick, joint_torques=torques, contacts_active=contacts_active)
        if self.config.joint_references:
            tau = self.dt / 2  # references at mid-period: the PD corrects deviations from the QP's motion
            joint_positions = q[7:] + v[6:] * tau + 0.5 * accelerations[6:] * tau**2 + self.joint_offsets
            joint_velocities = v[6:] + accelerations[6:] * tau
            command = WbcCommand(
                tick=tick,
                joint_torques=torques,
                joint_positions=joint_positions,
                joint_velocities=joint_velocities,
                contacts_active=contacts_active,
            )
        return command

    # ------------------------------------------------------------------ pieces

    def _set_references(self, terms: RobotTerms, plan: PlannerOutput, mpc: MpcSolution, *, stance, tick: int, time: float) -> None:
        gains = self.config.gains
        knot = mpc.knot_in_effect(tick=tick, base_dt=self.base_dt)
        targets = {}
        for name in stance:
            count = self.corner_counts[name]
            forces = np.asarray(mpc.corner_forces[name][knot]) if name in mpc.corner_forces else np.zeros((1, 3))
            if forces.shape[0] != count:  # an MPC with other corners: share its total equally
                forces = np.tile(forces.sum(axis=0) / count, (count, 1))
            targets[name] = forces
        self.force_task.targets = targets
        self.force_task.rotations = {n: plan.contact_plan.active_phase(n, time).rotation for n in stance}
        # The MPC's prediction, interpolated at the current time.
        s = (time - mpc.tick * self.base_dt) / mpc.knot_dt
        k = int(np.clip(np.floor(s), 0, len(mpc.com_position) - 2))
        alpha = float(np.clip(s - k, 0.0, 1.0))
        com_ref = (1 - alpha) * mpc.com_position[k] + alpha * mpc.com_position[k + 1]
        vel_ref = (1 - alpha) * mpc.com_velocity[k] + alpha * mpc.com_velocity[k + 1]
        ang_ref = (1 - alpha) * mpc.angular_momentum[k] + alpha * mpc.angular_momentum[k + 1]
        accel_ff = mpc.total_force(knot) / self.mass + GRAVITY
        com_velocity = terms.momentum[:3] / self.mass
        linear = self.mass * (accel_ff + gains.com_kp * (com_ref - terms.com) + gains.com_kd * (vel_ref - com_velocity))
        angular = gains.angular_momentum_kd * (ang_ref - terms.momentum[3:])
        self.momentum_task.desired = np.concatenate([linear, angular])
        swings = {}
        trajectories = plan.swing_trajectories or {}
        for name in self.robot.contact_names:
            if name not in stance and name in trajectories:
                swings[name] = trajectories[name](time)
        self.swing_task.targets = swings

    def _build(self, terms: RobotTerms, plan: PlannerOutput, layout: VariableLayout, *, time: float) -> QpProblem:
        nv, n = self.nv, layout.size
        gains, config = self.config.gains, self.config
        problem = QpProblem(layout)
        for task in self.tasks:
            task.add_to(problem.hessian, problem.gradient, terms, layout)
        # Σ J_kᵀ f over all stance corners, as a (nv, n_forces) block.
        contact_transpose = np.zeros((nv, n - nv))
        eq_rows, eq_rhs = [], []
        in_rows, in_low, in_up = [], [], []
        for name in layout.stance:
            contact = terms.contacts[name]
            columns = layout.force_slice(name)
            offset = columns.start - nv
            for j, jacobian in enumerate(contact.corner_jacobians):
                contact_transpose[:, offset + 3 * j : offset + 3 * j + 3] = jacobian.T
            phase = plan.contact_plan.active_phase(name, time)
            rotation_ref = phase.rotation
            cone = linearized_cone(self.mu) @ rotation_ref.T  # rows act on world forces
            normal = rotation_ref[:, 2]
            for j in range(self.corner_counts[name]):
                block = np.zeros((5, n))
                block[:4, offset + nv + 3 * j : offset + nv + 3 * j + 3] = cone[:4]
                block[4, offset + nv + 3 * j : offset + nv + 3 * j + 3] = normal
                in_rows.append(block)
                # |t·f| ≤ μ n·f ≤ μ f_max, so t·f − μ n·f ≥ −2 μ f_max: an exact, never
                # active lower bound (huge bounds spoil ProxQP's infeasibility test).
                in_low.append([-2.0 * self.mu * config.max_normal_force - 1.0] * 4 + [config.min_normal_force])
                in_up.append([0.0] * 4 + [config.max_normal_force])
            # Contact held: 3 rows for a point foot, 6 for a flat one.
            rows = 3 if self.corner_counts[name] == 1 else 6
            error = np.zeros(6)
            error[:3] = contact.position - phase.position
            if rows == 6:
                error[3:] = -pin.log3(rotation_ref @ contact.rotation.T)
            desired = -gains.contact_kd * contact.velocity - gains.contact_kp * error
            row = np.zeros((rows, n))
            row[:, :nv] = contact.jacobian[:rows]
            eq_rows.append(row)
            eq_rhs.append(desired[:rows] - contact.drift[:rows])
        # Floating-base rows of the dynamics: M_b v̇ − Σ J_bᵀ f = −h_b.
        base = np.zeros((6, n))
        base[:, :nv] = terms.mass_matrix[:6]
        base[:, nv:] = -contact_transpose[:6]
        eq_rows.insert(0, base)
        eq_rhs.insert(0, -terms.bias[:6])
        # Torque limits: −τ_max ≤ M_j v̇ + h_j − Σ J_jᵀ f ≤ τ_max.
        torque = np.zeros((nv - 6, n))
        torque[:, :nv] = terms.mass_matrix[6:]
        torque[:, nv:] = -contact_transpose[6:]
        in_rows.append(torque)
        in_low.append(-self.torque_limits - terms.bias[6:])
        in_up.append(self.torque_limits - terms.bias[6:])
        problem.eq_matrix = np.vstack(eq_rows)
        problem.eq_vector = np.concatenate(eq_rhs)
        problem.in_matrix = np.vstack(in_rows)
        problem.in_lower = np.concatenate([np.asarray(x, float) for x in in_low])
        problem.in_upper = np.concatenate([np.asarray(x, float) for x in in_up])
        self._contact_transpose = contact_transpose
        return problem

    def _solver(self, layout: VariableLayout, problem: QpProblem) -> PersistentQp:
        solver = self._solvers.get(layout.stance)
        if solver is None:
            solver = PersistentQp(
                layout.size,
                problem.eq_matrix.shape[0],
                problem.in_matrix.shape[0],
                max_iterations=self.config.max_iterations,
                eps_abs=self.config.eps_abs,
            )
            self._solvers[layout.stance] = solver
        return solver

    def _torques(self, terms: RobotTerms, layout: VariableLayout, accelerations: np.ndarray, forces: np.ndarray) -> np.ndarray:
        generalized = terms.mass_matrix @ accelerations + terms.bias - self._contact_transpose @ forces
        return np.clip(generalized[6:], -self.torque_limits, self.torque_limits)

    def _fallback(self, terms: RobotTerms, *, tick: int, contacts_active) -> WbcCommand:
        self.fallback_count += 1
        torques = self._previous_torques if self._previous_torques is not None else terms.gravity_torque[6:].copy()
        torques = np.clip(torques, -self.torque_limits, self.torque_limits)
        return WbcCommand(
            tick=tick,
            joint_torques=torques,
            joint_positions=self.nominal_joint_positions.copy(),
            joint_velocities=np.zeros(self.nv - 6),
            contacts_active=contacts_active,
        )
