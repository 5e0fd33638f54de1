"""Time-series logging of a run (one row per simulator measurement), a step
hook (:mod:`~layered_locomotion.scheduler.hooks`): the last of every run."""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from layered_locomotion.messages import MpcSolution, PlannerOutput, RobotState, WbcCommand
from layered_locomotion.scheduler.hooks import LayerStep, StepHook


class Recorder(StepHook):
    """Collects one row per simulator measurement: the initial state and
    the true state after each simulator step, with the command applied.

    Columns: ``time`` [s], ``com`` [m], ``com_velocity`` [m/s],
    ``angular_momentum`` [kg m^2/s], ``com_reference`` [m] and
    ``com_velocity_reference`` [m/s] (the held plan sampled at that time),
    ``contact/<name>`` [m] and ``active/<name>``, ``force/<name>`` (measured
    ground force on the contact [N], NaN if the backend does not measure it),
    ``force_desired/<name>`` (the held MPC solution's force on the contact at
    the knot in effect [N]), ``base_position`` [m] and ``base_quaternion``
    (wxyz) when the state has ``qpos``, ``joint_torques`` [N m] when the held
    command has torques, ``mpc_tick`` (tick of the held MPC solution, -1 if
    none), ``mpc_fallback``, and every numeric entry of the held MPC solution's
    ``diagnostics`` as ``mpc/<key>``.
    """

    def __init__(self, *, base_dt: float = 1e-3) -> None:
        self.base_dt = base_dt
        self._columns: dict[str, list] = defaultdict(list)
        self._diagnostics: list[dict] = []
        self._torques: list[tuple[int, np.ndarray]] = []
        # The held plan and MPC solution of each row: the reference and desired
        # forces are evaluated in batches in arrays() (per tick it costs more
        # than the simulator step).
        self._plans: list[PlannerOutput | None] = []
        self._solutions: list[MpcSolution | None] = []
        self._ticks: list[int] = []
        self._contact_names: list[str] = []
        self._contact_columns: dict[str, tuple[list, list, list]] = {}  # contact -> its three columns

    def after_reset(self, step: LayerStep) -> None:
        assert step.state is not None
        self.record(step.state, step.plan, step.mpc, None)

    def after_layer(self, step: LayerStep) -> None:
        if step.layer == "sim":
            assert step.state is not None
            self.record(step.state, step.plan, step.mpc, step.command)

    def record(
        self,
        state: RobotState,
        plan: PlannerOutput | None,
        mpc: MpcSolution | None,
        command: WbcCommand | None = None,
    ) -> None:
        row = self._columns
        row["time"].append(state.time)
        row["com"].append(state.centroidal.com_position)
        row["com_velocity"].append(state.com_velocity)
        row["angular_momentum"].append(state.centroidal.angular_momentum)
        self._plans.append(plan)
        self._solutions.append(mpc)
        self._ticks.append(state.tick)
        if not self._contact_names:
            self._contact_names = list(state.contact_positions)
        columns = self._contact_columns
        for name, position in state.contact_positions.items():
            if name not in columns:  # the column lists, found once (this runs every sim tick)
                columns[name] = (row[f"contact/{name}"], row[f"active/{name}"], row[f"force/{name}"])
            positions, active, forces = columns[name]
            positions.append(position)
            active.append(bool(state.contacts_active[name]))
            measured = None if state.contact_forces is None else state.contact_forces.get(name)
            forces.append(np.full(3, np.nan) if measured is None else measured)
        if state.qpos is not None:
            row["base_position"].append(state.qpos[:3])
            row["base_quaternion"].append(state.qpos[3:7])
        if command is not None and command.joint_torques is not None:
            self._torques.append((len(row["time"]) - 1, np.asarray(command.joint_torques, float)))
        row["mpc_tick"].append(-1 if mpc is None else mpc.tick)
        row["mpc_fallback"].append(False if mpc is None else mpc.fallback)
        self._diagnostics.append({} if mpc is None else mpc.diagnostics)

    def arrays(self) -> dict[str, np.ndarray]:
        """The columns as arrays; diagnostics are NaN in rows without them."""
        out = {name: np.array(values) for name, values in self._columns.items()}
        if self._plans:
            out.update(self._references(out["time"]))
            out.update(self._desired_forces())
        keys = {key for row in self._diagnostics for key in row}
        for key in sorted(keys):
            shape = next(np.shape(row[key]) for row in self._diagnostics if key in row)
            out[f"mpc/{key}"] = np.array(
                [
                    np.asarray(row[key], dtype=float) if key in row else np.full(shape, np.nan)
                    for row in self._diagnostics
                ]
            )
        if self._torques:
            torques = np.full((len(out["time"]), len(self._torques[0][1])), np.nan)
            for index, value in self._torques:
                torques[index] = value
            out["joint_torques"] = torques
        return out

    def _references(self, times: np.ndarray) -> dict[str, np.ndarray]:
        """``com_reference`` / ``com_velocity_reference``: each row's held plan
        sampled at the row's time, one ``sample`` call per run of rows holding
        the same plan."""
        position = np.full((len(times), 3), np.nan)
        velocity = np.full((len(times), 3), np.nan)
        for start, stop, plan in _runs(self._plans):
            if plan is None:
                continue
            reference = plan.com_trajectory.sample(times[start:stop])
            position[start:stop] = reference.com_position
            velocity[start:stop] = reference.com_velocity
        return {"com_reference": position, "com_velocity_reference": velocity}

    def _desired_forces(self) -> dict[str, np.ndarray]:
        """``force_desired/<name>``: the held solution's force on the contact at
        the knot in effect at each row's tick."""
        count = len(self._solutions)
        out = {f"force_desired/{name}": np.full((count, 3), np.nan) for name in self._contact_names}
        ticks = np.asarray(self._ticks)
        for start, stop, solution in _runs(self._solutions):
            if solution is None:
                continue
            knots = np.array([solution.knot_in_effect(tick=int(t), base_dt=self.base_dt) for t in ticks[start:stop]])
            for name in self._contact_names:
                if name in solution.corner_forces:
                    totals = solution.corner_forces[name].sum(axis=1)  # (N, 3)
                    out[f"force_desired/{name}"][start:stop] = totals[knots]
        return out


def _runs(items: list) -> list[tuple[int, int, object]]:
    """``(start, stop, item)`` for each run of consecutive identical objects."""
    runs: list[tuple[int, int, object]] = []
    start = 0
    for index in range(1, len(items) + 1):
        if index == len(items) or items[index] is not items[start]:
            runs.append((start, index, items[start]))
            start = index
    return runs
