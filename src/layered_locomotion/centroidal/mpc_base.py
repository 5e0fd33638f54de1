"""Shared implementation of the CasADi centroidal MPCs.

:class:`OcpMpc` builds the nominal :class:`CentroidalOcp` once, lets a
subclass extend it (:meth:`OcpMpc.extend`), compiles it, and at each call
fills the parameters from the measured state and the plan, warm-starts from
the previous solution shifted by one knot, and converts the result to SI.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import numpy as np

from layered_locomotion.centroidal.mpc_config import CentroidalMpcConfig
from layered_locomotion.centroidal.nlp import CompiledNlp, NlpBuilder, NlpResult
from layered_locomotion.centroidal.stability import adaptive_feedback, lyapunov_rate, tracking_errors
from layered_locomotion.centroidal.ocp import GRAVITY_NORM, CentroidalOcp, OcpContact, OcpWeights, contact_schedule
from layered_locomotion.config.layer import BuildContext
from layered_locomotion.config.robot import robot_corners
from layered_locomotion.interfaces.mpc import CentroidalMpc
from layered_locomotion.messages import MpcSolution, PlannerOutput, RobotState, shift_knots, whole_knots


def robot_contacts(robot: Any) -> list[OcpContact]:
    """Contacts and corners of a robot description."""
    return [OcpContact(name, np.asarray(value, float)) for name, value in robot_corners(robot).items()]


class OcpMpc(CentroidalMpc):
    """Centroidal MPC on the shared OCP. Subclasses add terms in :meth:`extend`
    and parameter values in :meth:`extra_parameters`."""

    problem_name = "centroidal_mpc"

    def __init__(self, config: CentroidalMpcConfig, context: BuildContext) -> None:
        super().__init__()
        self.config = config
        self.mass = float(context.robot.mass)
        self.mpc_period_s = context.layer_dt
        self.horizon = config.horizon_knots
        self.knot_dt = config.knot_dt
        friction = config.friction if config.friction is not None else context.robot.friction
        self.contacts = robot_contacts(context.robot)
        builder = NlpBuilder()
        weights = config.weights
        self.ocp = config.ocp_class()(
            builder,
            **config.ocp_options(),
            contacts=self.contacts,
            horizon=self.horizon,
            knot_dt=self.knot_dt,
            friction=friction,
            box_lower=np.array(config.contact_box_lower),
            box_upper=np.array(config.contact_box_upper),
            weights=OcpWeights(
                com=tuple(weights.com),
                angular_momentum=weights.angular_momentum,
                contact_position=weights.contact_position,
                force_symmetry=weights.force_symmetry,
                force_rate=tuple(weights.force_rate),
                force=weights.force,
                force_tangential=weights.force_tangential,
                orientation=tuple(weights.orientation),
                angular_velocity=tuple(weights.angular_velocity),
            ),
            model=config.prediction_model(context),
        )
        self.extend(self.ocp, builder)
        sqp = config.solver in ("sqp", "sqp_rti")
        self.nlp: CompiledNlp = builder.build(
            solver=config.solver,
            options=config.nlpsol_options(),
            name=self.problem_name,
            sqp=config.sqp_settings() if sqp else None,
            state_blocks=("com", "vel", *self.ocp.model.blocks, "position") if sqp else (),
            feasibility_tolerance=config.feasibility_tolerance,
        )
        self._last_result: NlpResult | None = None
        self._last_result_time = 0.0

    # ------------------------------------------------------------------ hooks

    def extend(self, ocp: CentroidalOcp, builder: NlpBuilder) -> None:
        """Add variables, parameters, constraints or cost terms (default: none)."""

    def extra_parameters(
        self, state: RobotState, reference: Any, *, time: float
    ) -> dict[str, np.ndarray]:
        """Values of the parameters added in :meth:`extend`."""
        return {}

    def disturbance_estimate(self) -> np.ndarray:
        """θ̂ per unit mass [m/s^2] used in the logged V̇ (zero unless the
        variant estimates a disturbance)."""
        return np.zeros(3)

    def diagnostics(self, result: NlpResult, parameters: dict[str, np.ndarray], reference: Any) -> dict[str, Any]:
        """Values reported in ``MpcSolution.diagnostics``: for every variant,
        eq. 17 at the first knot on the solution applied, with the gains
        ``k1``, ``k2`` and :meth:`disturbance_estimate` (the paper's Fig. 3
        evaluates the nominal MPC the same way, with θ̂ = 0):
        ``lyapunov_rate`` (``−z1ᵀk1z1 − z2ᵀk2z2 + z1ᵀz2 + z2ᵀν``),
        ``feedback_force`` (``m u_n`` [N]), ``nu_force`` (``m ν`` [N]) and
        ``theta_hat`` (``m θ̂`` [N])."""
        k1, k2 = np.asarray(self.config.k1, float), np.asarray(self.config.k2, float)
        errors = tracking_errors(
            parameters["com0"], parameters["vel0"], reference.com_position[0], reference.com_velocity[0], k1
        )
        theta = self.disturbance_estimate()
        feedback = adaptive_feedback(errors, reference.com_acceleration[0], theta, k1, k2)
        total = np.zeros(3)
        for contact in self.contacts:
            active = parameters[f"active/{contact.name}"][0, 0]
            for j in range(len(contact.corners)):
                total += active * result.values[f"force/{contact.name}/{j}"][:, 0]
        nu = total - feedback
        return {
            "lyapunov_rate": float(lyapunov_rate(errors, nu, k1, k2)),
            "feedback_force": self.mass * feedback,
            "nu_force": self.mass * nu,
            "theta_hat": self.mass * theta,
        }

    # ------------------------------------------------------------------ solve

    def reset(self, *, initial_state: RobotState) -> None:
        super().reset(initial_state=initial_state)
        self._last_result = None
        self.nlp.reset()

    def knot_times(self, time: float) -> np.ndarray:
        return time + self.knot_dt * np.arange(self.horizon + 1)

    def parameters(self, state: RobotState, plan: PlannerOutput, *, time: float):
        """Parameter values of the nominal problem, and the sampled reference."""
        mass = self.mass
        times = self.knot_times(time)
        reference = plan.com_trajectory.sample(times)
        contact_plan = plan.contact_plan
        values: dict[str, np.ndarray] = {
            "com0": state.centroidal.com_position,
            "vel0": state.centroidal.linear_momentum / mass,
            "com_ref": reference.com_position.T,
            "disturbance": np.zeros(3),
        }
        values.update(self.ocp.model.parameter_values(
            state, reference, mass=mass, com_trajectory=plan.com_trajectory
        ))
        active = {c.name: contact_plan.phase_indices(c.name, times)[1].astype(float) for c in self.contacts}
        n_active = sum(active.values())[: self.horizon]
        for contact in self.contacts:
            name = contact.name
            share = np.divide(active[name][: self.horizon], n_active, out=np.zeros(self.horizon), where=n_active > 0)
            schedule = contact_schedule(
                contact_plan, name, times, time=time, active=active[name], position0=state.contact_positions[name], weight_share=share
            )
            values.update(self.ocp.contact_values(name, schedule))
        return values, reference

    def initial_guess(self, parameters: dict[str, np.ndarray], *, time: float) -> np.ndarray:
        """Previous solution shifted by the knots elapsed, else the reference."""
        if self.config.warm_start and self._last_result is not None:
            elapsed = Fraction(str(time)) - Fraction(str(self._last_result_time))
            shift = whole_knots(elapsed, self.knot_dt)
            guess = {name: shift_knots(value, shift, axis=1) for name, value in self._last_result.values.items()}
        else:
            guess = self.ocp.initial_guess(parameters)
            for contact in self.contacts:
                name = contact.name
                share = parameters[f"weight_share/{name}"][0]
                for j in range(len(contact.corners)):
                    force = np.zeros((3, self.horizon))
                    force[2] = GRAVITY_NORM * share / len(contact.corners)
                    guess[f"force/{name}/{j}"] = force
        if "com" in self.nlp.variables:  # anchor the states we know exactly
            guess["com"] = np.array(guess["com"], copy=True)
            guess["com"][:, 0] = parameters["com0"]
        return self.nlp.pack_variables(guess)

    def solve(self, state: RobotState, plan: PlannerOutput, *, tick: int, time: float) -> MpcSolution:
        parameters, reference = self.parameters(state, plan, time=time)
        parameters.update(self.extra_parameters(state, reference, time=time))
        initial = self.initial_guess(parameters, time=time)
        lam_g = None
        if self.nlp.uses_duals and self.config.warm_start and self._last_result is not None:
            lam_g = self._last_result.lam_g  # multipliers kept (not shifted)
        result = self.nlp.solve(parameters, initial_x=initial, lam_g=lam_g)
        self._last_result = result
        self._last_result_time = time
        return self._to_solution(result, parameters, reference, tick=tick)

    def _to_solution(
        self, result: NlpResult, parameters: dict[str, np.ndarray], reference: Any, *, tick: int
    ) -> MpcSolution:
        mass = self.mass
        values = result.values
        corner_forces, positions, footholds = {}, {}, {}
        for contact in self.contacts:
            name = contact.name
            active = parameters[f"active/{name}"][0]
            stacked = np.stack([values[f"force/{name}/{j}"].T for j in range(len(contact.corners))], axis=1)
            corner_forces[name] = mass * stacked * active[: self.horizon, None, None]
            positions[name] = values[f"position/{name}"].T.copy()
            footholds[name] = positions[name][_foothold_knot(active)]
        return MpcSolution(
            tick=tick,
            knot_dt=self.knot_dt,
            corner_forces=corner_forces,
            contact_positions=positions,
            footholds=footholds,
            com_position=values["com"].T.copy(),
            com_velocity=values["vel"].T.copy(),
            angular_momentum=mass * values["angmom"].T,
            stats=result.stats,
            diagnostics=self.diagnostics(result, parameters, reference),
        )


def _foothold_knot(active: np.ndarray) -> int:
    """Knot whose contact location is the contact's current or next placement:
    0 if on the ground now, else the first touchdown knot, else the last knot."""
    if active[0] > 0.5:
        return 0
    touchdowns = np.flatnonzero(active > 0.5)
    return int(touchdowns[0]) if touchdowns.size else len(active) - 1
