"""MuJoCo simulation backend.

Each :meth:`MujocoSimulator.step` applies the held :class:`WbcCommand` for one
sim period: ``ctrl = τ_ff + Kp (q_ref − q) + Kd (q̇_ref − q̇)`` (the PD only when
the command carries references), plus the scenario's pushes and constant
force, then integrates one MuJoCo step. The step is split into
``mj_step2`` / ``mj_step1`` so that the positions, contacts and kinematics
measured at the end of the step belong to the new state.

The measured centroidal state comes from the *controller's* Pinocchio model
evaluated at the simulated joint state, as a robot's state estimator would:
an unmodelled payload moves the robot but is not in the reported mass or CoM.

The measured ground forces are the contact forces MuJoCo's constraint solver
applied during the step just taken (read after ``mj_step2``, on the contacts
that step used); which feet touch is read from the new state's contacts
(after ``mj_step1``). After ``mj_step1`` the contact list is the new state's
but ``efc_force`` is not: reading it there indexes the previous solve's
forces by the new contacts' rows, which on a touchdown or lift-off gives
arbitrary values (docs/mujoco.md, "Measured contact forces"). The list a
solve uses is the one the previous ``mj_step1`` (or the reset's
``mj_forward``) made, so the one pass over it that finds the touching feet
also lists, for the next step's forces, the rows between a foot and the
ground.

A geom touches the ground only when it penetrates it (contact distance ≤ 0):
MuJoCo lists contacts up to the geoms' ``margin`` away. A robot geom other
than the contacts' and the description's ``ground_contact_bodies`` touching
the ground is a fall.

MuJoCo's warnings (``MjData.warning``) are counted over the run and reported
by :meth:`warning_counts`; their text goes to the Python logger of this module
instead of a ``MUJOCO_LOG.TXT`` in the working directory. MuJoCo's automatic
reset on a NaN/Inf/huge position, velocity or acceleration is disabled: the
state stays non-finite and is reported as a fall, never as a robot teleported
back to its initial pose.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator, Mapping
from dataclasses import replace
from typing import NamedTuple

import mujoco
import numpy as np
import pinocchio as pin

from layered_locomotion.config.layer import BuildContext
from layered_locomotion.config.robot import ModelRobot
from layered_locomotion.config.scenario import PushConfig
from layered_locomotion.exceptions import ConfigError
from layered_locomotion.interfaces.sim import SimulationBackend
from layered_locomotion.messages import CentroidalState, FallCause, PlannerOutput, RobotState, WbcCommand
from layered_locomotion.sim import mujoco_scene_builder as scene
from layered_locomotion.sim.mujoco_config import MujocoSimConfig
from layered_locomotion.terrain import terrain_rng


_log = logging.getLogger(__name__)

_WARNINGS = tuple(mujoco.mjtWarning(w) for w in range(int(mujoco.mjtWarning.mjNWARNING)))
_BAD_QPOS, _BAD_QVEL = int(mujoco.mjtWarning.mjWARN_BADQPOS), int(mujoco.mjtWarning.mjWARN_BADQVEL)


def _log_mujoco_warning(message: str) -> None:
    _log.warning("MuJoCo: %s", message)


def install_warning_handler() -> None:
    """Route MuJoCo's warning text to this module's logger (it is global to the
    process; a handler someone else installed is left in place). Without one,
    MuJoCo appends it to ``MUJOCO_LOG.TXT`` in the working directory."""
    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_log_mujoco_warning)


def _rpy_to_wxyz(rpy: tuple[float, float, float]) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_euler2Quat(quat, np.asarray(rpy, dtype=float), "xyz")
    return quat


class _Push:
    """A scheduled force on one scene body."""

    def __init__(self, *, config: PushConfig, body: int) -> None:
        self.config, self.force, self.body = config, np.asarray(config.force, dtype=float), body

    def active(self, time: float) -> bool:
        return self.config.is_active(time)


class _FootRows(NamedTuple):
    """The rows of one contact list between a foot geom and the ground, as
    plain lists (a handful of rows: NumPy's per-call cost would dominate).

    Attributes:
        rows: contact rows, in list order.
        feet: each row's contact (foot) index.
        ground_second: indices into ``rows`` of the rows whose ``geom2`` is
            the ground (their frame's force is the foot's on the ground: negated).
        one_per_foot: no foot has two rows.
        every_foot: one row per foot, in foot order (the rows' forces are the feet's).
    """

    rows: list[int]
    feet: list[int]
    ground_second: list[int]
    one_per_foot: bool
    every_foot: bool


_NO_ROWS = _FootRows([], [], [], True, False)


class _GroundContacts(NamedTuple):
    """One pass over a contact list: the feet that penetrate the ground, the
    first other robot geom that does as (robot geom, ground geom), and the
    foot rows."""

    touching: list[bool]
    other: tuple[int, int] | None
    foot_rows: _FootRows


class _ContactRotations(Mapping[str, np.ndarray]):
    """Contact name -> contact frame orientation (3, 3), from one (n, 9) copy
    of the bodies' rotations taken at the measurement and split into
    per-contact arrays when first read (the controllers seldom read them, the
    recorder never)."""

    __slots__ = ("_names", "_rotations", "_split")

    def __init__(self, names: tuple[str, ...], rotations: np.ndarray) -> None:
        self._names, self._rotations = names, rotations
        self._split: dict[str, np.ndarray] | None = None

    def _mapping(self) -> dict[str, np.ndarray]:
        if self._split is None:
            self._split = dict(zip(self._names, self._rotations.reshape(-1, 3, 3)))
        return self._split

    def __getitem__(self, name: str) -> np.ndarray:
        return self._mapping()[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)

    def __repr__(self) -> str:
        return repr(self._mapping())


class MujocoSimulator(SimulationBackend):
    """The robot of ``robot: {kind: model}`` in a MuJoCo scene with the scenario's
    terrain, payload and pushes."""

    def __init__(self, config: MujocoSimConfig, context: BuildContext) -> None:
        if not isinstance(context.robot, ModelRobot):
            raise ConfigError(
                f"the mujoco simulator needs robot kind 'model', got {context.robot.kind!r}", path="robot.kind"
            )
        install_warning_handler()
        self.config = config
        self.robot = context.robot.robot_model()
        self.base_dt = context.base_dt
        self.period_ticks = context.period_ticks
        scenario = context.scenario
        robot = self.robot
        root = scene.root_body_name(robot)

        spec = scene.robot_spec(robot)
        if scenario.payload is not None:
            scene.add_payload(spec, scenario.payload, carrier=scenario.payload.body or root)
        for index, push in enumerate(scenario.pushes):
            scene.robot_body(spec, push.body or root, path=f"scenario.pushes.{index}.body")
        scene.ensure_light(spec)
        ground_friction = scenario.ground.friction if scenario.ground.friction is not None else robot.friction
        scene.add_terrain(spec, scenario.terrain, rng=terrain_rng(scenario.terrain, context.rng), friction=ground_friction)
        if scenario.ground.friction is not None:
            scene.set_ground_friction(spec, scenario.ground.friction)
        self.model = scene.compile_scene(spec, robot)
        self.model.opt.timestep = context.layer_dt
        self.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
        self.model.opt.integrator = (
            mujoco.mjtIntegrator.mjINT_IMPLICITFAST if config.integrator == "implicitfast" else mujoco.mjtIntegrator.mjINT_EULER
        )
        self.data = mujoco.MjData(self.model)

        m = self.model
        self.root_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, root)
        self.pushes = [
            _Push(config=p, body=mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, p.body or root))
            for p in scenario.pushes
        ]
        # A growing payload: its mass is set before each step's dynamics.
        self._growing_payload = scenario.payload if scenario.payload and scenario.payload.growth else None
        self._payload_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, scene.PAYLOAD_BODY)
        self.com_force = np.asarray(scenario.com_force, dtype=float)
        self.com_force_start = scenario.com_force_start_s
        self._com_force_on = bool(np.any(self.com_force))

        # Robot bodies/geoms by name: the scene's indices may differ from robot.mj_model's.
        self.contact_bodies = [
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, robot.mj_model.body(int(b)).name)
            for b in robot.contact_body_ids
        ]
        self._contact_body_index = np.array(self.contact_bodies, dtype=int)
        self.foot_geoms: list[set[int]] = []
        for geoms in robot.contact_geom_ids:
            mapped = set()
            for geom in geoms:
                body = int(robot.mj_model.geom_bodyid[geom])
                rank = geom - int(robot.mj_model.body_geomadr[body])
                scene_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, robot.mj_model.body(body).name)
                mapped.add(int(m.body_geomadr[scene_body]) + rank)
            self.foot_geoms.append(mapped)
        self.geom_to_contact = {g: i for i, geoms in enumerate(self.foot_geoms) for g in geoms}
        # geom -> contact index; -1: a fall if it touches the ground; -2: allowed to touch.
        self.geom_foot = np.full(m.ngeom, -1, dtype=int)
        for body in robot.ground_contact_body_ids:
            scene_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, robot.mj_model.body(body).name)
            self.geom_foot[m.geom_bodyid == scene_body] = -2
        for geom, index in self.geom_to_contact.items():
            self.geom_foot[geom] = index
        # Ground: every geom welded to the world (floor and terrain).
        self.ground_geom = m.body_weldid[m.geom_bodyid] == 0
        self.ground_geom_list: list[bool] = self.ground_geom.tolist()  # per-step lookups
        self.geom_foot_list: list[int] = self.geom_foot.tolist()

        self.kp = robot.joint_kp * config.pd_gain_scale
        self.kd = robot.joint_kd * config.pd_gain_scale
        self.pin_data = robot.pin_model.createData()
        self._mass = robot.mass  # a sum over the bodies: once
        self._last_forces = np.zeros((len(self.foot_geoms), 3))  # of the last step [N]
        self._zero3 = np.zeros(3)
        self._contact_offsets = np.asarray(robot.contact_offsets, dtype=float)[:, :, None]  # (n, 3, 1)
        self._offsets_zero = not np.any(self._contact_offsets)  # the contact points are the bodies' origins
        self._not_measured = CentroidalState(np.zeros(3), np.zeros(3), np.zeros(3))  # of a non-finite state
        self._foot_rows = _NO_ROWS  # of the contact list the next solve uses
        self._every_foot = list(range(len(self.foot_geoms)))

        # Views of MjData's and MjModel's fixed-size arrays, taken once: each
        # attribute access builds a new view, and these are read every step.
        d = self.data
        self._ctrl, self._qfrc_applied = d.ctrl, d.qfrc_applied
        self._qpos, self._qvel, self._joint_qpos = d.qpos, d.qvel, d.qpos[7:]
        self._xpos, self._xmat = d.xpos, d.xmat
        self._warning_numbers = d.warning.number
        self._joint_damping = m.dof_damping[6:]
        self._damped: bool | None = None  # the joint damping holds Kd (None: not set yet)
        self._pd_term = np.zeros(m.nu)  # a PD term, computed in place
        self._zero_torques = np.zeros(m.nu)
        self._recorder = None
        self._sink_limit: float | None = None  # CoM height over the lowest contact that is a fall [m]
        self._warnings = dict.fromkeys(_WARNINGS, 0)  # MuJoCo's warnings so far this run
        if config.video_path is not None:
            from layered_locomotion.sim.mujoco_video import VideoRecorder

            self._recorder = VideoRecorder(m, path=config.video_path, fps=config.video_fps)

    # ------------------------------------------------------------------ run

    def reset(self, *, plan: PlannerOutput | None = None) -> RobotState:
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        qpos = self.robot.nominal_configuration()
        if self.config.initial_base_position is not None:
            qpos[:3] = self.config.initial_base_position
        qpos[3:7] = _rpy_to_wxyz(self.config.initial_base_rpy)
        d.qpos[:] = qpos
        d.qvel[:] = 0.0
        self._set_payload_mass(0.0)
        mujoco.mj_forward(m, d)
        self._warnings = dict.fromkeys(_WARNINGS, 0)
        self._collect_warnings()
        self._sink_limit = None
        state = self._measure(0)
        if self.config.fall_height_fraction > 0.0:
            self._sink_limit = self.config.fall_height_fraction * self._com_height_over_feet(state)
        return state

    def step(self, command: WbcCommand, *, tick: int, time: float) -> RobotState:
        m, d = self.model, self.data
        self.joint_torques(command, out=self._ctrl)  # (also sets the PD's joint damping)
        self._apply_external_forces(time)
        mujoco.mj_step2(m, d)
        # The forces of this step's solve, on the contacts it used, before mj_step1 replaces them.
        forces = self._ground_forces(self._foot_rows)
        # mj_step1 computes the next step's mass matrix and gravity: with the mass at its time.
        self._set_payload_mass(time + m.opt.timestep)
        mujoco.mj_step1(m, d)
        if self._recorder is not None:
            self._recorder.maybe_capture(d, time=time + m.opt.timestep)
        bad_state = self._collect_warnings()
        return self._measure(tick + self.period_ticks, forces=forces, known_finite=not bad_state)

    def _set_payload_mass(self, time: float) -> None:
        """The growing payload's mass at ``time`` [s] into the model (no-op without one)."""
        payload = self._growing_payload
        if payload is None:
            return
        mass = payload.mass_at(time)
        if mass != self.model.body_mass[self._payload_body]:
            scene.set_body_mass(self.model, self._payload_body, mass=mass,
                                inertia=scene.payload_inertia(mass, payload.size))

    def payload_mass(self) -> float:
        """The simulated payload's mass now [kg] (0 without one)."""
        return float(self.model.body_mass[self._payload_body]) if self._payload_body >= 0 else 0.0

    def _collect_warnings(self) -> bool:
        """Count MuJoCo's warnings since the last call; whether one of them said
        that ``qpos`` or ``qvel`` has a NaN, an infinity or a value beyond
        ``mjMAXVAL`` (``mj_step1`` checks both, ``mj_forward`` does not)."""
        # Moved into our counters and zeroed, so that each occurrence is seen
        # (MuJoCo passes the text to the handler only when its counter is 0).
        numbers = self._warning_numbers  # a view of MjData's counters
        counts = numbers.tolist()  # (a few ints: cheaper to test in Python)
        if not any(counts):
            return False
        for index, count in enumerate(counts):
            if count:
                self._warnings[_WARNINGS[index]] += count
        numbers[:] = 0
        return bool(counts[_BAD_QPOS] or counts[_BAD_QVEL])

    def warning_counts(self) -> dict[str, int]:
        return {warning.name: count for warning, count in self._warnings.items() if count}

    def close(self) -> None:
        if self._recorder is not None:
            self._recorder.close()
            self._recorder = None

    # ------------------------------------------------------------------ actuation

    def joint_torques(self, command: WbcCommand, *, out: np.ndarray | None = None) -> np.ndarray:
        """Motor torques [N m] for ``command`` at the current state (before clipping
        to the actuator ranges, which MuJoCo applies), and the joint damping;
        ``out``: the array to write them to (size ``nu``; default: a new one).

        The PD's damping ``−Kd q̇`` is not in the returned torque: it is MuJoCo's
        joint damping (``dof_damping`` = Kd while the command has velocity
        references), which the ``implicitfast`` integrator treats implicitly. An
        explicit ``Kd`` at 1 kHz is unstable on light joints (Kd dt / I > 2 for a
        wrist), where a motor board running at tens of kHz is not.
        """
        torque = np.zeros(self.model.nu) if out is None else out
        if command.joint_torques is not None:
            np.add(self._zero_torques, command.joint_torques, out=torque)  # 0 + τ, not a copy: +0 for a -0
        else:
            torque.fill(0.0)
        damped = False
        if self.config.joint_pd:
            term = self._pd_term
            if command.joint_positions is not None:
                np.subtract(command.joint_positions, self._joint_qpos, out=term)
                term *= self.kp
                torque += term
            if command.joint_velocities is not None:
                np.multiply(self.kd, command.joint_velocities, out=term)
                torque += term
                damped = True
        if damped is not self._damped:  # written only when it changes
            self._joint_damping[:] = self.kd if damped else 0.0
            self._damped = damped
        return torque

    def _apply_external_forces(self, time: float) -> None:
        """The scenario's pushes and CoM force at ``time`` [s] into ``qfrc_applied``."""
        m, d = self.model, self.data
        applied = self._qfrc_applied
        applied.fill(0.0)
        zero = self._zero3
        for push in self.pushes:
            if push.active(time):
                mujoco.mj_applyFT(m, d, push.force, zero, d.xipos[push.body], push.body, applied)
        if self._com_force_on and time >= self.com_force_start - 1e-9:
            point = d.subtree_com[self.root_body]
            mujoco.mj_applyFT(m, d, self.com_force, zero, point, self.root_body, applied)

    # ------------------------------------------------------------------ measurement

    def contact_forces(self) -> dict[str, np.ndarray]:
        """Contact name -> total force the ground exerted on that foot during
        the last step (at reset: the passive forces of the initial state) [N],
        world frame."""
        return dict(zip(self.robot.contact_names, self._last_forces))

    def _ground_contacts(self) -> _GroundContacts:
        """One pass over the current contact list (see :class:`_GroundContacts`)."""
        d = self.data
        touching = [False] * len(self.foot_geoms)
        if d.ncon == 0:
            return _GroundContacts(touching, None, _NO_ROWS)
        # A handful of contacts: plain Python on lists beats NumPy's per-call
        # overhead here (this runs every sim step).
        contact = d.contact  # each attribute access builds a wrapper: once
        ground, geom_foot = self.ground_geom_list, self.geom_foot_list
        other = None
        rows, feet, ground_second = [], [], []
        for row, ((geom1, geom2), dist) in enumerate(zip(contact.geom.tolist(), contact.dist.tolist())):
            ground_first = ground[geom1]
            if ground_first == ground[geom2]:
                continue  # not exactly one side is the ground
            foot = geom_foot[geom2 if ground_first else geom1]
            if foot >= 0:
                # Every listed row may carry force, the ones within the margin too.
                rows.append(row)
                feet.append(foot)
                if not ground_first:
                    ground_second.append(len(feet) - 1)
                if dist <= 0.0:  # listed up to the geoms' margin away; touching means penetrating
                    touching[foot] = True
            elif foot == -1 and dist <= 0.0 and other is None:
                other = (geom2, geom1) if ground_first else (geom1, geom2)
        if not rows:
            return _GroundContacts(touching, other, _NO_ROWS)
        every_foot = feet == self._every_foot
        foot_rows = _FootRows(rows, feet, ground_second, every_foot or len(set(feet)) == len(feet), every_foot)
        return _GroundContacts(touching, other, foot_rows)

    def _ground_forces(self, foot_rows: _FootRows) -> np.ndarray:
        """The force the ground exerts on each foot (n_feet, 3) [N], world frame,
        summed over the foot's rows, from the last constraint solve.

        Valid only while ``d.contact`` is the list ``foot_rows`` was read from
        and that solve used (after ``mj_forward`` or ``mj_step2``, not after
        ``mj_step1``)."""
        rows = foot_rows.rows
        if not rows:
            return np.zeros((len(self.foot_geoms), 3))
        m, d = self.model, self.data
        wrenches = np.empty((len(rows), 6))  # in each row's contact frame
        for index, row in enumerate(rows):
            mujoco.mj_contactForce(m, d, row, wrenches[index])
        # Frame rows are the axes (normal first, from geom1 to geom2); the force
        # in that frame is the one geom1 exerts on geom2. Negating the wrench
        # negates the product exactly.
        for index in foot_rows.ground_second:
            np.negative(wrenches[index], out=wrenches[index])
        frames = d.contact.frame
        # The rows are in list order; often all of them, or a run of them: a slice, not a gather.
        frames = frames[rows[0] : rows[-1] + 1] if rows[-1] - rows[0] == len(rows) - 1 else frames[rows]
        world = (frames.reshape(-1, 3, 3).transpose(0, 2, 1) @ wrenches[:, :3, None])[..., 0]
        if foot_rows.every_foot:
            return world
        forces = np.zeros((len(self.foot_geoms), 3))
        if foot_rows.one_per_foot:
            forces[foot_rows.feet] = world
        else:
            np.add.at(forces, foot_rows.feet, world)  # in row order
        return forces

    def _measure(self, tick: int, *, forces: np.ndarray | None = None, known_finite: bool = False) -> RobotState:
        """The state at ``tick``, with ``forces`` (n_feet, 3) [N] as the measured
        ground forces; None: from the current solve (valid after ``mj_forward``).
        ``known_finite``: ``mj_step1`` checked this ``qpos`` and ``qvel`` and did
        not warn, so every value is finite (within ``mjMAXVAL``)."""
        robot = self.robot
        contacts = self._ground_contacts()
        self._foot_rows = contacts.foot_rows  # the next solve's contact list
        if forces is None:
            forces = self._ground_forces(contacts.foot_rows)
        self._last_forces = forces
        qpos, qvel = self._qpos.copy(), self._qvel.copy()
        finite = known_finite or bool(np.isfinite(qpos).all() and np.isfinite(qvel).all())
        if finite:
            q, v = robot.mujoco_to_pinocchio(qpos, qvel)
            momentum = pin.computeCentroidalMomentum(robot.pin_model, self.pin_data, q, v)
            centroidal = CentroidalState(self.pin_data.com[0], momentum.linear, momentum.angular)
        else:
            centroidal = self._not_measured
        # All contact frames at once; indexing copies (MuJoCo's arrays change with the next step).
        rotations = self._xmat[self._contact_body_index]
        position = self._xpos[self._contact_body_index]
        if not self._offsets_zero:
            position += (rotations.reshape(-1, 3, 3) @ self._contact_offsets)[..., 0]
        names = robot.contact_names
        state = RobotState(
            tick=tick,
            time=tick * self.base_dt,
            mass=self._mass,
            centroidal=centroidal,
            contact_positions=dict(zip(names, position)),
            contact_rotations=_ContactRotations(names, rotations),
            contacts_active=dict(zip(names, contacts.touching)),
            qpos=qpos,
            qvel=qvel,
            contact_forces=dict(zip(names, forces)),
        )
        if not finite:
            cause = FallCause(state.time, "non_finite")
        elif self.config.fall_on_contact and contacts.other is not None:
            cause = FallCause(state.time, "contact", self._contact_pair_names(*contacts.other))
        elif self._sink_limit is not None and (
            centroidal.com_position[2] - min(position[:, 2].tolist()) < self._sink_limit
        ):  # the CoM has come down towards the feet (see fall_height_fraction)
            cause = FallCause(state.time, "sunk")
        else:
            return state
        return replace(state, fallen=True, fall_cause=cause)

    def _contact_pair_names(self, robot_geom: int, ground_geom: int) -> tuple[str, str]:
        """The robot geom's body and the ground geom's name (its body's when unnamed)."""
        m = self.model
        ground = m.geom(ground_geom).name or m.body(int(m.geom_bodyid[ground_geom])).name
        return m.body(int(m.geom_bodyid[robot_geom])).name, ground

    @staticmethod
    def _com_height_over_feet(state: RobotState) -> float:
        return float(state.centroidal.com_position[2] - min(p[2] for p in state.contact_positions.values()))
