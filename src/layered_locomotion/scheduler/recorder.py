"""Time-series logging of a run (one row per simulator measurement)."""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from layered_locomotion.messages import MpcSolution, PlannerOutput, RobotState, WbcCommand


class Recorder:
    """Collects one row per simulator measurement.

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
        if plan is not None:
            reference = plan.com_trajectory.sample([state.time])
            row["com_reference"].append(reference.com_position[0])
            row["com_velocity_reference"].append(reference.com_velocity[0])
        else:
            row["com_reference"].append(np.full(3, np.nan))
            row["com_velocity_reference"].append(np.full(3, np.nan))
        knot = None if mpc is None else mpc.knot_in_effect(tick=state.tick, base_dt=self.base_dt)
        for name, position in state.contact_positions.items():
            row[f"contact/{name}"].append(position)
            row[f"active/{name}"].append(bool(state.contacts_active[name]))
            measured = None if state.contact_forces is None else state.contact_forces.get(name)
            row[f"force/{name}"].append(np.full(3, np.nan) if measured is None else measured)
            desired = (
                np.full(3, np.nan)
                if knot is None or name not in mpc.corner_forces
                else mpc.corner_forces[name][knot].sum(axis=0)
            )
            row[f"force_desired/{name}"].append(desired)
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
