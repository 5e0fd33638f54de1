"""Whole-body QP controller: task-space inverse dynamics (ProxSuite by default).

Variables ``x = [v̇, f]``: accelerations (Pinocchio ``v`` convention) and the
world-frame force at every corner of every stance contact. Hard constraints:

* floating-base dynamics: ``M_b v̇ + h_b = Σ J_kᵀ[b] f_k`` (the 6 unactuated rows);
* stance contacts held: ``J v̇ + J̇ v = −Kd ẋ − Kp e`` (3 rows for a point foot,
  6 for a flat foot with several corners);
* per corner: linearised friction pyramid ``|f_t| ≤ friction_scale μ f_n`` and
  ``f_min ≤ f_n ≤ f_max`` (normal and tangents of the planned contact frame;
  ``f_max`` ramps from and to 0 over ``contact_ramp_s`` at touchdown and lift-off);
* torque limits on ``τ = M_j v̇ + h_j − Σ J_kᵀ[j] f_k``.

Tasks (weighted least squares, :mod:`.qp_tasks`, the list set by
``wbc.tasks``): the MPC's corner forces of the knot in effect, centroidal
momentum rate towards the MPC's predicted CoM, velocity and angular momentum,
base orientation (upright at the plan's heading, yaw rate and pitch —
``ComTrajectory.heading_at``, ``yaw_rate_at``, ``pitch_at`` — or at the
initial heading when the trajectory plans none), optionally a torso frame at
the same orientation, swing-foot trajectories from
the plan (a flat foot also held at the orientation of the phase it lands in),
nominal posture, regularisation.

The QP solver (:mod:`.qp_backends`, ``wbc.qp_solver``): by default one
persistent ``proxsuite.proxqp.dense.QP`` per stance set (its size depends on
it), warm-started from its previous solution and updated with
``update_preconditioner=False``; or any solver qpsolvers has installed.

Speed (the step runs at the WBC rate, and at these sizes numpy's per-call
overhead, not arithmetic, is the cost): each stance set keeps a
:class:`StanceQp` with preallocated matrices filled in place through views
of their per-tick blocks made once, index arrays for its rows and columns,
the rows of its corners in the MPC's stacked forces, and the parts that
change only with the planned contact frames (friction rows,
force/posture/regularisation Hessians); see
:mod:`.qp_tasks` for the cost assembly and :mod:`.qp_model` for the terms.

Fallback (counted in :attr:`WholeBodyQp.fallback_count`): when the solver finds
no solution (ProxQP does not report ``PROXQP_SOLVED``, a qpsolvers solver
reports none) or raises, the command is the last successful torques
(on the first tick: the joint rows of the generalised gravity ``g(q)``) with
joint references at the nominal posture and zero velocity, so the simulator's
joint PD holds the robot in its nominal posture.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from layered_locomotion.centroidal.friction import linearized_cone
from layered_locomotion.config.layer import BuildContext
from layered_locomotion.config.robot import ModelRobot
from layered_locomotion.exceptions import ConfigError, ModelError
from layered_locomotion.interfaces.wbc import WholeBodyController
from layered_locomotion.messages import GRAVITY, ContactPhase, MpcSolution, PlannerOutput, RobotState, WbcCommand
from layered_locomotion.rotations import yaw_only, yaw_rotation
from layered_locomotion.wbc.qp_backends import QpProblem, qp_backend
from layered_locomotion.wbc.qp_config import WholeBodyQpConfig
from layered_locomotion.wbc.qp_model import RobotTerms, RobotTermsBuilder
from layered_locomotion.wbc.qp_tasks import (
    AccelerationTask,
    FixedHessianTask,
    FrameOrientationTask,
    Task,
    TaskReferences,
    VariableLayout,
    stacked_acceleration_rows,
)

_UNLIMITED_TORQUE = 1e4  # [N m] stands for "no limit": finite, moderate bounds keep ProxQP well scaled


def base_orientation_reference(plan: PlannerOutput, time: float) -> tuple[np.ndarray, float] | None:
    """The base orientation ``R_z(heading) R_y(pitch)`` and yaw rate [rad/s] the
    plan's CoM trajectory asks for at ``time`` [s], or ``None`` when it plans
    no heading."""
    trajectory = plan.com_trajectory
    heading = trajectory.heading_at(time)
    if heading is None:
        return None
    return _pitched(float(heading), float(trajectory.pitch_at(time))), float(trajectory.yaw_rate_at(time))


def _pitched(yaw: float, pitch: float) -> np.ndarray:
    """``R_z(yaw) R_y(pitch)``."""
    rotation = yaw_rotation(yaw)
    if pitch != 0.0:
        c, s = math.cos(pitch), math.sin(pitch)
        rotation = rotation @ np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    return rotation


def _as_slice_if_contiguous(indices: list[int]) -> slice | np.ndarray:
    """A slice (a view, no copy) when ``indices`` are consecutive, else an index array."""
    if indices and indices == list(range(indices[0], indices[-1] + 1)):
        return slice(indices[0], indices[-1] + 1)
    return np.array(indices, dtype=int)


class _ProblemBlocks:
    """Views of the blocks of a :class:`QpProblem` that change every tick (a
    slice costs as much as the small copy into it: made once per stance set).

    Cost: ``acceleration_hessian`` (``v̇`` block of H) and its part of the
    fixed tasks, ``acceleration_gradient``, ``force_gradient``. Equalities:
    ``base_*`` (the 6 floating-base rows: ``v̇`` and force columns, right-hand
    side), ``held_*`` (the contact rows). Inequalities: ``torque_*`` (the joint
    torque rows: columns, bounds).
    """

    def __init__(self, problem: QpProblem, fixed_hessian: np.ndarray, *, nv: int, torque_rows: slice) -> None:
        self.acceleration_hessian = problem.hessian[:nv, :nv]
        self.fixed_acceleration_hessian = fixed_hessian[:nv, :nv]
        self.acceleration_gradient = problem.gradient[:nv]
        self.force_gradient = problem.gradient[nv:]
        self.base_accelerations = problem.eq_matrix[:6, :nv]
        self.base_forces = problem.eq_matrix[:6, nv:]
        self.base_rhs = problem.eq_vector[:6]
        self.held_accelerations = problem.eq_matrix[6:, :nv]
        self.held_rhs = problem.eq_vector[6:]
        self.torque_accelerations = problem.in_matrix[torque_rows, :nv]
        self.torque_forces = problem.in_matrix[torque_rows, nv:]
        self.torque_lower = problem.in_lower[torque_rows]
        self.torque_upper = problem.in_upper[torque_rows]


class StanceQp:
    """The QP of one stance set, kept across ticks (see the module doc).

    Attributes:
        layout: variable layout; problem: preallocated matrices; solver: its backend.
        contact_ids: robot indices of the stance contacts (rows of the stacked
            contact terms); flat: positions in ``stance`` of the contacts held on
            6 rows (several corners).
        corner_rows: rows of ``RobotTerms.corner_jacobians`` of the stance corners.
        corner_owner: for each stance corner, its contact's position in ``stance``.
        held_contact, held_axis: for each contact equality row, the contact (its
            position in ``stance``) and the frame axis (0-5) it holds; held_ids:
            that contact's robot index.
        torque_rows: the inequality rows of the joint torques.
        rotations: planned contact frames of the stance contacts (of ``phases``),
            (n_stance, 3, 3); corner_rotations: the same per corner (a new array
            only when the frames change).
        fixed_hessian: Hessian of the :class:`FixedHessianTask` s for those frames.
    """

    def __init__(self, layout: VariableLayout, terms_builder: RobotTermsBuilder, config: WholeBodyQpConfig, mu: float) -> None:
        self.layout = layout
        counts = np.array(layout.corner_counts, dtype=int)
        self.contact_ids = np.array([terms_builder.contact_index[n] for n in layout.stance], dtype=int)
        held = [3 if count == 1 else 6 for count in layout.corner_counts]
        self.flat = [i for i, rows in enumerate(held) if rows == 6]
        self.held_contact = np.repeat(np.arange(len(held)), held)
        self.held_axis = np.concatenate([np.arange(rows) for rows in held]) if held else np.zeros(0, int)
        self.corner_rows = _as_slice_if_contiguous(
            [i for n in layout.stance for i in range(terms_builder.corner_rows[n].start, terms_builder.corner_rows[n].stop)]
        )
        self.held_ids = self.contact_ids[self.held_contact]  # robot index of each held row
        self.corner_owner = np.repeat(np.arange(len(counts)), counts)
        corners = int(counts.sum())
        joints = layout.nv - 6
        self.torque_rows = slice(5 * corners, 5 * corners + joints)
        self.problem = QpProblem(layout.size, 6 + sum(held), 5 * corners + joints)
        # Pyramid rows: |t·f| ≤ μ n·f ≤ μ f_max, so t·f − μ n·f ≥ −2 μ f_max: an exact,
        # never active lower bound (huge bounds spoil ProxQP's infeasibility test).
        facet_lower = -2.0 * mu * config.max_normal_force - 1.0
        self.problem.in_lower[: 5 * corners] = np.tile([facet_lower] * 4 + [config.min_normal_force], corners)
        self.problem.in_upper[: 5 * corners] = np.tile([0.0] * 4 + [config.max_normal_force], corners)
        self.normal_rows = 5 * np.arange(corners) + 4  # each corner's normal-force row
        self.cone = linearized_cone(mu)[:4]
        self.mpc_corner_rows: dict[tuple, np.ndarray | bool] = {}
        self.phases: tuple[ContactPhase, ...] | None = None
        self.rotations: np.ndarray | None = None
        self.corner_rotations = np.zeros((0, 3, 3))
        self.fixed_hessian = np.zeros_like(self.problem.hessian)
        self.blocks = _ProblemBlocks(self.problem, self.fixed_hessian, nv=layout.nv, torque_rows=self.torque_rows)
        self.solver = qp_backend(
            config, size=layout.size, n_eq=self.problem.eq_matrix.shape[0], n_in=self.problem.in_matrix.shape[0]
        )

    def corner_rows_of(self, mpc_corner_counts: dict[str, int]) -> np.ndarray | bool:
        """Rows of the stance corners in the MPC's corners stacked contact after
        contact (``mpc_corner_counts``: contact -> its corners, in the MPC's
        order), or ``False`` when the MPC lacks a stance contact or has other
        corners for one."""
        starts, start = {}, 0
        for name, count in mpc_corner_counts.items():
            starts[name], start = start, start + count
        rows = []
        for name, count in zip(self.layout.stance, self.layout.corner_counts):
            if mpc_corner_counts.get(name) != count:
                return False
            rows.extend(range(starts[name], starts[name] + count))
        return np.array(rows, dtype=int)

    def set_contact_frames(self, phases: tuple[ContactPhase, ...]) -> bool:
        """Friction rows for the planned contact frames of the stance ``phases``,
        rebuilt only when their rotations change. Returns whether they changed
        (the fixed Hessian then needs :meth:`rebuild_fixed_hessian`)."""
        # Phases are frozen (read-only arrays): the same objects have the same rotations.
        if self.phases is not None and all(a is b for a, b in zip(phases, self.phases)):
            return False
        self.phases = phases
        rotations = np.array([phase.rotation for phase in phases]).reshape(-1, 3, 3)
        if self.rotations is not None and rotations.tobytes() == self.rotations.tobytes():
            return False
        self.rotations = rotations
        self.corner_rotations = rotations[self.corner_owner]
        layout, problem = self.layout, self.problem
        for k, owner in enumerate(self.corner_owner):
            rotation = rotations[owner]
            row, columns = 5 * k, slice(layout.nv + 3 * k, layout.nv + 3 * k + 3)
            problem.in_matrix[row : row + 4, columns] = self.cone @ rotation.T  # rows act on world forces
            problem.in_matrix[row + 4, columns] = rotation[:, 2]
        return True

    def rebuild_fixed_hessian(self, fixed_tasks: list[FixedHessianTask]) -> None:
        """The fixed tasks' Hessian for the current frames (their targets set)."""
        self.fixed_hessian[:] = 0.0
        for task in fixed_tasks:
            if task.weight != 0.0:
                task.add_hessian(self.fixed_hessian, self.layout)
        # Only the acceleration block changes tick to tick; the rest stays as set here.
        self.problem.hessian[:] = self.fixed_hessian


class WholeBodyQp(WholeBodyController):
    """Task-space inverse dynamics for a ``robot: {kind: model}`` (see module doc).

    Attributes:
        tasks: the QP's tasks, in stacking order (``wbc.tasks``).
        fallback_count: QP failures handled by the fallback command.
        last_status: the solver's status of the last solve.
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
        self._lowest_torques = -self.torque_limits
        nominal_qpos = robot.nominal_configuration()
        self.nominal_joint_positions = nominal_qpos[7:].copy()  # MuJoCo convention, for the fallback
        nominal_q, _ = robot.mujoco_to_pinocchio(nominal_qpos, np.zeros(robot.nv))
        self.joint_offsets = nominal_qpos[7:] - nominal_q[7:]
        self.corner_counts = {name: len(c) for name, c in zip(robot.contact_names, robot.contact_corners)}
        self.tasks: tuple[Task, ...] = tuple(
            task_config.build(mass=self.mass, nominal_joint_positions=nominal_q[7:])
            for task_config in config.tasks.enabled().values()
        )
        frames = tuple(t.frame for t in self.tasks if isinstance(t, FrameOrientationTask))
        try:
            self.terms_builder = RobotTermsBuilder(robot, orientation_frames=frames)
        except ModelError as error:
            raise ConfigError(str(error), path="wbc.tasks") from None
        self.acceleration_tasks = [t for t in self.tasks if isinstance(t, AccelerationTask)]
        self.fixed_tasks = [t for t in self.tasks if isinstance(t, FixedHessianTask)]
        self.fallback_count = 0
        self._stance_qps: dict[tuple[str, ...], StanceQp] = {}
        self._knots: dict[tuple, int] = {}
        self._previous_torques: np.ndarray | None = None
        self.last_status = "not run"
        self.last_iterations = 0
        self._last_solution, self._last_layout = np.zeros(0), None
        self.last_accelerations = np.zeros(self.nv)
        self._initial_orientation = np.eye(3)
        self._no_yaw_rate = np.zeros(3)
        self._no_yaw_rate.setflags(write=False)

    @property
    def last_forces(self) -> dict[str, np.ndarray]:
        """Contact name -> corner forces of the last solution [N], (n, 3) (built on
        demand: most ticks nobody reads them)."""
        layout, x = self._last_layout, self._last_solution
        if layout is None:
            return {}
        return {n: x[layout.force_slice(n)].reshape(-1, 3) for n in layout.stance}

    def task(self, name: str) -> Task:
        """The task named ``name`` (its key under ``wbc.tasks``)."""
        for task in self.tasks:
            if task.name == name:
                return task
        raise KeyError(f"no task {name!r}; the tasks are {[t.name for t in self.tasks]}")

    # ------------------------------------------------------------------ layer

    def reset(self, *, initial_state: RobotState) -> None:
        self.fallback_count = 0
        self._stance_qps.clear()
        self._previous_torques = None
        self._last_solution, self._last_layout = np.zeros(0), None
        if initial_state.qpos is None:
            raise ConfigError("the whole_body_qp controller needs a full-body state (qpos)", path="sim")
        q, _ = self.robot.mujoco_to_pinocchio(initial_state.qpos, initial_state.qvel)
        terms = self.terms_builder.compute(q, np.zeros(self.nv))
        self._initial_orientation = yaw_only(terms.base_rotation)

    def step(
        self, state: RobotState, plan: PlannerOutput, mpc: MpcSolution, *, tick: int, time: float
    ) -> WbcCommand:
        if state.qpos is None or state.qvel is None:
            raise ConfigError("the whole_body_qp controller needs a full-body state (qpos, qvel)", path="sim")
        q, v = self.robot.mujoco_to_pinocchio(state.qpos, state.qvel)
        terms = self.terms_builder.compute(q, v)
        names, active_phase = self.robot.contact_names, plan.contact_plan.active_phase
        phases = [active_phase(n, time) for n in names]
        stance_phases = tuple(phase for phase in phases if phase is not None)
        stance = tuple(n for n, phase in zip(names, phases) if phase is not None)
        qp = self._stance_qp(stance)
        frames_changed = qp.set_contact_frames(stance_phases)
        if self.config.contact_ramp_s > 0.0:
            self._ramp_normal_forces(qp, stance_phases, time)
        references = self._references(terms, plan, mpc, qp, tick=tick, time=time)
        for task in self.tasks:
            task.follow(references)
        if frames_changed:
            qp.rebuild_fixed_hessian(self.fixed_tasks)
        self._fill_cost(terms, qp)
        self._fill_constraints(terms, qp)
        try:
            x, status, iterations = qp.solver.solve(qp.problem)
        except Exception as error:  # backends raise ValueError/RuntimeError/their own on bad input
            x, status, iterations = None, f"error: {type(error).__name__}: {error}", 0
            qp.solver.forget()
        self.last_status, self.last_iterations = status, iterations
        contacts_active = {n: phase is not None for n, phase in zip(names, phases)}
        if x is None:
            return self._fallback(terms, tick=tick, contacts_active=contacts_active)
        return self._command(terms, qp, x, tick=tick, contacts_active=contacts_active)

    # ------------------------------------------------------------------ pieces

    def _command(self, terms: RobotTerms, qp: StanceQp, x: np.ndarray, *, tick: int, contacts_active) -> WbcCommand:
        """The command of the solution ``x`` (and the ``last_*`` it leaves)."""
        q, v = terms.q, terms.v
        accelerations = x[: self.nv]
        torques = self._torques(terms, qp, x)
        self.last_accelerations = accelerations
        self._last_solution, self._last_layout = x, qp.layout
        self._previous_torques = torques
        if not self.config.joint_references:
            return WbcCommand(tick=tick, joint_torques=torques, contacts_active=contacts_active)
        tau = self.dt / 2  # references at mid-period: the PD corrects deviations from the QP's motion
        joint_accelerations, joint_velocities = accelerations[6:], v[6:]
        joint_positions = q[7:] + joint_velocities * tau + joint_accelerations * (0.5 * tau**2) + self.joint_offsets
        joint_velocities = joint_velocities + joint_accelerations * tau
        return WbcCommand(
            tick=tick,
            joint_torques=torques,
            joint_positions=joint_positions,
            joint_velocities=joint_velocities,
            contacts_active=contacts_active,
        )

    def ramp_fraction(self, phase: ContactPhase, time: float) -> float:
        """How far [0, 1] into its touchdown ramp, or before its lift-off
        ramp, the stance ``phase`` is at ``time`` [s] (1: no ramp binds)."""
        ramp = self.config.contact_ramp_s
        fraction = 1.0
        if phase.start_time > 0.0:
            fraction = min(fraction, (time - phase.start_time) / ramp)
        if math.isfinite(phase.end_time):
            fraction = min(fraction, (phase.end_time - time) / ramp)
        return min(max(fraction, 0.0), 1.0)

    def _ramp_normal_forces(self, qp: StanceQp, phases: tuple[ContactPhase, ...], time: float) -> None:
        """Bounds of the corners' normal forces for this tick: the ramp's share
        of ``contact_ramp_force`` while a contact is in a ramp, else
        ``max_normal_force``."""
        config = self.config
        full = config.contact_ramp_force if config.contact_ramp_force is not None else -self.mass * GRAVITY[2]
        upper = np.empty(qp.normal_rows.size)
        start = 0
        for phase, count in zip(phases, qp.layout.corner_counts):
            fraction = self.ramp_fraction(phase, time)
            upper[start : start + count] = config.max_normal_force if fraction >= 1.0 else fraction * full / count
            start += count
        if np.any(upper > qp.problem.in_upper[qp.normal_rows]):
            # A warm-started ProxQP keeps the old duals of a bound that was
            # active, finds them still optimal and does not move off the old
            # bound: a rising bound starts the solve afresh.
            qp.solver.forget()
        qp.problem.in_upper[qp.normal_rows] = upper
        qp.problem.in_lower[qp.normal_rows] = np.minimum(config.min_normal_force, upper)

    def _stance_qp(self, stance: tuple[str, ...]) -> StanceQp:
        qp = self._stance_qps.get(stance)
        if qp is None:
            layout = VariableLayout(nv=self.nv, stance=stance, corner_counts=tuple(self.corner_counts[n] for n in stance))
            qp = self._stance_qps[stance] = StanceQp(layout, self.terms_builder, self.config, self.mu)
        return qp

    def _knot_in_effect(self, mpc: MpcSolution, tick: int) -> int:
        """``mpc.knot_in_effect``, memoised: it depends only on the ticks elapsed,
        the knot period and the horizon, and its exact arithmetic is slow."""
        key = (tick - mpc.tick, mpc.knot_dt, mpc.horizon)
        knot = self._knots.get(key)
        if knot is None:
            if len(self._knots) > 1024:
                self._knots.clear()
            knot = self._knots[key] = mpc.knot_in_effect(tick=tick, base_dt=self.base_dt)
        return knot

    def _references(
        self, terms: RobotTerms, plan: PlannerOutput, mpc: MpcSolution, qp: StanceQp, *, tick: int, time: float
    ) -> TaskReferences:
        """What the plan and the MPC ask of the tasks at this tick."""
        knot = self._knot_in_effect(mpc, tick)
        corner_forces, total_force = self._force_targets(mpc, knot, qp)
        com, velocity, angular_momentum = self._mpc_prediction(mpc, time=time)
        orientation = base_orientation_reference(plan, time)
        if orientation is None:  # e.g. the stand planner: keep the initial heading
            base_orientation, yaw_rate = self._initial_orientation, 0.0
        else:
            base_orientation, yaw_rate = orientation
        # A shared read-only zero while the plan asks no yaw rate (the tasks do not write it).
        angular_velocity = self._no_yaw_rate if yaw_rate == 0.0 else np.array([0.0, 0.0, yaw_rate])
        trajectories = plan.swing_trajectories
        swing = {
            name: trajectories[name].sample(time)
            for name in self.robot.contact_names
            if name not in qp.layout.stance and name in trajectories
        }
        # Flat feet swing at the orientation they land with (point feet have none).
        contact_plan = plan.contact_plan
        orientations = {
            name: contact_plan.current_or_next_phase(name, time).rotation
            for name in swing
            if self.corner_counts[name] > 1
        }
        return TaskReferences(
            time=time,
            layout=qp.layout,
            corner_rotations=qp.corner_rotations,
            corner_forces=corner_forces,
            total_force=total_force,
            com_position=com,
            com_velocity=velocity,
            angular_momentum=angular_momentum,
            base_orientation=base_orientation,
            base_angular_velocity=angular_velocity,
            swing=swing,
            swing_orientations=orientations,
        )

    def _force_targets(self, mpc: MpcSolution, knot: int, qp: StanceQp) -> tuple[np.ndarray, np.ndarray]:
        """The MPC's forces at ``knot`` [N]: of the stance corners (n_corners, 3),
        and their total over all of the MPC's corners (3,) (``mpc.total_force(knot)``)."""
        forces = mpc.corner_forces
        if not forces:
            return self._force_targets_by_contact({}, qp.layout), np.zeros(3)
        # The MPC's corners stacked in one array; the stance corners are rows of it
        # when the MPC has the robot's corners (the rows memoised per corner set).
        stacked = np.concatenate([f[knot] for f in forces.values()])
        key = tuple((name, f.shape[1]) for name, f in forces.items())
        rows = qp.mpc_corner_rows.get(key)
        if rows is None:
            rows = qp.mpc_corner_rows[key] = qp.corner_rows_of(dict(key))
        if isinstance(rows, bool):  # the MPC's corners differ from the robot's
            targets = self._force_targets_by_contact({name: f[knot] for name, f in forces.items()}, qp.layout)
        else:
            targets = stacked[rows]
        return targets, stacked.sum(axis=0)

    def _force_targets_by_contact(self, knot_forces: dict[str, np.ndarray], layout: VariableLayout) -> np.ndarray:
        """The MPC's corner forces of the stance corners, (n_corners, 3), when the
        MPC's corners per contact are not the robot's: a contact the MPC has
        with other corners gets its total shared equally, a missing one zero."""
        targets = []
        for name, count in zip(layout.stance, layout.corner_counts):
            forces = knot_forces[name] if name in knot_forces else np.zeros((1, 3))
            if forces.shape[0] != count:  # an MPC with other corners: share its total equally
                forces = np.tile(forces.sum(axis=0) / count, (count, 1))
            targets.append(forces)
        return np.concatenate(targets, dtype=float) if targets else np.zeros((0, 3))

    def _mpc_prediction(self, mpc: MpcSolution, *, time: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The MPC's predicted CoM [m], velocity [m/s] and angular momentum
        [kg m²/s], interpolated linearly between its knots at ``time`` [s]."""
        # Scalars: Python's math is faster than numpy's here.
        s = (time - mpc.tick * self.base_dt) / mpc.knot_dt
        k = min(max(math.floor(s), 0), len(mpc.com_position) - 2)
        alpha = min(max(s - k, 0.0), 1.0)
        blend = np.array([1.0 - alpha, alpha])
        return (
            blend @ mpc.com_position[k : k + 2],
            blend @ mpc.com_velocity[k : k + 2],
            blend @ mpc.angular_momentum[k : k + 2],
        )

    def _fill_constraints(self, terms: RobotTerms, qp: StanceQp) -> None:
        """Fill the constraints of ``qp.problem`` in place for this tick (the
        friction rows are set with the contact frames), through the blocks of
        :class:`StanceQp` (views made once)."""
        blocks = qp.blocks
        mass_matrix, bias = terms.mass_matrix, terms.bias
        corner_jacobians = terms.corner_jacobians[qp.corner_rows]  # the J_k of Σ J_kᵀ f_k
        # Floating-base rows of the dynamics: M_b v̇ − Σ J_bᵀ f = −h_b.
        blocks.base_accelerations[:] = mass_matrix[:6]
        np.negative(corner_jacobians[:, :6].T, out=blocks.base_forces)
        np.negative(bias[:6], out=blocks.base_rhs)
        # Contacts held: J v̇ = −Kd ẋ − Kp e − J̇ v (3 rows for a point foot, 6 for a flat one).
        blocks.held_accelerations[:] = terms.contact_jacobians[qp.held_ids, qp.held_axis]
        blocks.held_rhs[:] = self._held_contact_rhs(terms, qp)
        # Torque limits: −τ_max ≤ M_j v̇ + h_j − Σ J_jᵀ f ≤ τ_max.
        blocks.torque_accelerations[:] = mass_matrix[6:]
        np.negative(corner_jacobians[:, 6:].T, out=blocks.torque_forces)
        joint_bias = bias[6:]
        np.subtract(self._lowest_torques, joint_bias, out=blocks.torque_lower)
        np.subtract(self.torque_limits, joint_bias, out=blocks.torque_upper)

    def _fill_cost(self, terms: RobotTerms, qp: StanceQp) -> None:
        """``H = fixed + SᵀS`` on the acceleration block, ``g = −Sᵀs + fixed tasks'``."""
        layout, blocks = qp.layout, qp.blocks
        rows, targets = stacked_acceleration_rows(self.acceleration_tasks, terms, layout)
        np.add(blocks.fixed_acceleration_hessian, rows.T @ rows, out=blocks.acceleration_hessian)
        np.negative(rows.T @ targets, out=blocks.acceleration_gradient)
        blocks.force_gradient[:] = 0.0
        gradient = qp.problem.gradient
        for task in self.fixed_tasks:
            if task.weight != 0.0:
                task.add_gradient(gradient, terms, layout)

    def _held_contact_rhs(self, terms: RobotTerms, qp: StanceQp) -> np.ndarray:
        """``−Kd ẋ − Kp e − J̇ v`` of the held rows (``e``: the contact's pose error
        to its planned placement; not computed when ``Kp = 0``, the default)."""
        gains = self.config.held_contacts
        ids = qp.contact_ids
        desired = -gains.kd * terms.contact_velocities[ids] - terms.contact_drifts[ids]
        if gains.kp != 0.0:
            desired -= gains.kp * self._held_contact_error(terms, qp)
        return desired[qp.held_contact, qp.held_axis]

    def _held_contact_error(self, terms: RobotTerms, qp: StanceQp) -> np.ndarray:
        ids = qp.contact_ids
        error = np.zeros((ids.size, 6))
        if ids.size:
            error[:, :3] = terms.contact_positions[ids] - np.array([phase.position for phase in qp.phases])
        for i in qp.flat:
            error[i, 3:] = -pin.log3(qp.rotations[i] @ terms.contact_rotations[ids[i]].T)
        return error

    def _torques(self, terms: RobotTerms, qp: StanceQp, x: np.ndarray) -> np.ndarray:
        # The torque rows of the inequalities are [M_j, −Σ J_jᵀ]: τ = (that row) x + h_j.
        torques = qp.problem.in_matrix[qp.torque_rows] @ x + terms.bias[6:]
        return np.minimum(np.maximum(torques, self._lowest_torques), self.torque_limits)  # np.clip, cheaper

    def _fallback(self, terms: RobotTerms, *, tick: int, contacts_active) -> WbcCommand:
        self.fallback_count += 1
        if self._previous_torques is not None:
            torques = self._previous_torques
        else:
            torques = self.terms_builder.gravity_torque(terms.q)[6:]
        torques = np.clip(torques, -self.torque_limits, self.torque_limits)
        return WbcCommand(
            tick=tick,
            joint_torques=torques,
            joint_positions=self.nominal_joint_positions.copy(),
            joint_velocities=np.zeros(self.nv - 6),
            contacts_active=contacts_active,
        )
