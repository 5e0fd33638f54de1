"""Time-series logging of a run (one row per simulator measurement)."""

from __future__ import annotations

from collections import defaultdict

import numpy as np

from layered_locomotion.messages import MpcSolution, PlannerOutput, RobotState


class Recorder:
    """Collects one row per simulator measurement.

    Columns: ``time`` [s], ``com`` [m], ``com_velocity`` [m/s],
    ``angular_momentum`` [kg m^2/s], ``com_reference`` [m] and
    ``com_velocity_reference`` [m/s] (the held plan sampled at that time),
    ``contact/<name>`` [m] and ``active/<name>``, ``mpc_tick`` (tick of the held
    MPC solution, -1 if none), ``mpc_fallback``, and every numeric entry of the
    held MPC solution's ``diagnostics`` as ``mpc/<key>``.
    """

    def __init__(self) -> None:
        self._columns: dict[str, list] = defaultdict(list)
        self._diagnostics: list[dict] = []

    def record(
        self, state: RobotState, plan: PlannerOutput | None, mpc: MpcSolution | None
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
        for name, position in state.contact_positions.items():
            row[f"contact/{name}"].append(position)
            row[f"active/{name}"].append(bool(state.contacts_active[name]))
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
        return out
