"""The adaptive stable centroidal MPC.

On top of the nominal problem (same prediction model, cones, contact box and
cost), this variant

* keeps an estimate ``θ̂`` of a constant unknown force per unit mass on the CoM,
  integrated between calls from the *measured* state over the time actually
  elapsed between MPC calls (``θ̂ += γ Δt z2``), never with the horizon's Δ;
* defines the adaptive feedback ``u_n`` at each constrained knot and the
  decision ``ν = u − u_n``, where ``u`` is the aggregate contact force per unit
  mass. Multi-contact: the corner forces stay the decision variables and their
  sum over the active contacts *is* ``u_n + ν``; the optimiser spreads the
  aggregate force over the active corners (the symmetry and normal-force terms
  of the cost prefer an even spread), so the friction cone constrains each
  corner's share of the total force, not ``ν`` alone;
* adds the stability constraints of eq. (17): ``V̇``-decrease of the (z, θ̂)
  sub-dynamics, and the angular-momentum contraction or norm bound, at the first
  step or over the horizon, hard or with penalised slacks.
"""

from __future__ import annotations

from typing import Any

import casadi
import numpy as np

from layered_locomotion.centroidal.dynamics import casadi_ops
from layered_locomotion.centroidal.mpc_base import OcpMpc
from layered_locomotion.centroidal.nlp import NlpBuilder, NlpResult, QuadraticForm
from layered_locomotion.centroidal.ocp import CentroidalOcp
from layered_locomotion.centroidal.stability import (
    adaptation_update,
    adaptive_feedback,
    lyapunov_rate,
    tracking_errors,
)
from layered_locomotion.messages import CentroidalReference, RobotState
from layered_locomotion_plugins.mpc.stable.config import StableMpcConfig


LYAPUNOV_ROW_SCALE = 100.0
"""Scale the solvers see on the V̇-decrease row (its coefficients are ~1e-3..1e-1)."""


class StableMpc(OcpMpc):
    """Adaptive centroidal MPC with stability constraints."""

    problem_name = "stable_mpc"
    config: StableMpcConfig

    def __init__(self, config: StableMpcConfig, context) -> None:
        self.k1 = np.asarray(config.k1, dtype=float)
        self.k2 = np.asarray(config.k2, dtype=float)
        self.theta_hat = np.zeros(3)  # per unit mass [m/s^2]
        self._estimate_used = np.zeros(3)  # θ̂ of the last solve's constraints
        self._last_adaptation_time: float | None = None
        super().__init__(config, context)

    # ------------------------------------------------------------------ problem

    def constrained_knots(self) -> range:
        return range(1) if self.config.stability_knots == "first" else range(self.horizon)

    def extend(self, ocp: CentroidalOcp, builder: NlpBuilder) -> None:
        config, n = self.config, self.horizon
        ops = casadi_ops()
        self.vel_ref = builder.parameter("vel_ref", 3, n + 1)
        self.acc_ref = builder.parameter("acc_ref", 3, n + 1)
        theta_hat = builder.parameter("theta_hat", 3)
        k1, k2 = casadi.DM(self.k1), casadi.DM(self.k2)
        knots = self.constrained_knots()
        # V̇ = ½ yᵀQy in y = (z1, z2, ν): −z1ᵀk1z1 − z2ᵀk2z2 + z1ᵀz2 + z2ᵀν.
        eye = np.eye(3)
        self._lyapunov_form = np.block([
            [-2 * np.diag(self.k1), eye, 0 * eye], [eye, -2 * np.diag(self.k2), eye], [0 * eye, eye, 0 * eye],
        ])
        slack_lyapunov = slack_momentum = None
        if config.soft_constraints:
            slack_lyapunov = builder.variable("slack/lyapunov", 1, len(knots))
            builder.constrain(slack_lyapunov, lower=0.0, family="slack_bounds")
            builder.add_cost(config.slack_weight * casadi.sum2(slack_lyapunov))
            if config.angular_momentum_constraint != "none":
                slack_momentum = builder.variable("slack/angular_momentum", 1, len(knots))
                builder.constrain(slack_momentum, lower=0.0, family="slack_bounds")
                builder.add_cost(config.slack_weight * casadi.sum2(slack_momentum))
        for index, k in enumerate(knots):
            errors = tracking_errors(
                ocp.com[:, k], ocp.vel[:, k], ocp.com_ref[:, k], self.vel_ref[:, k], k1
            )
            u_n = adaptive_feedback(errors, self.acc_ref[:, k], theta_hat, k1, k2, ops=ops)
            nu = ocp.total_force(k) - u_n
            decrease = lyapunov_rate(errors, nu, k1, k2, ops=ops)
            if slack_lyapunov is not None:
                decrease = decrease - slack_lyapunov[0, index]
            # Its coefficients are ~1e-3..1e-1: scaled, the QP sees rows of order one.
            builder.constrain(
                decrease, upper=0.0, family="lyapunov_decrease", scale=LYAPUNOV_ROW_SCALE,
                quadratic_form=QuadraticForm(casadi.vertcat(errors.z1, errors.z2, nu), self._lyapunov_form),
            )
            if config.feedback_weight > 0:
                builder.add_least_squares(nu, config.feedback_weight)
            # η: the model's internal state (angular momentum, or the rigid
            # body's roll, pitch and Euler rates).
            eta = ocp.model.internal_state(ocp.rotational, k + 1)
            size = eta.value.shape[0]
            following = casadi.sumsqr(eta.value)
            if config.angular_momentum_constraint == "contraction":
                previous = ocp.model.internal_state(ocp.rotational, k).value
                momentum = following - casadi.sumsqr(previous)
                form = QuadraticForm(casadi.vertcat(eta.value, previous), np.diag([2.0] * size + [-2.0] * size))
            elif config.angular_momentum_constraint == "norm_bound":
                momentum = following - getattr(config, eta.bound_option) ** 2
                form = QuadraticForm(eta.value, 2.0 * np.eye(size))
            else:
                continue
            if slack_momentum is not None:
                momentum = momentum - slack_momentum[0, index]
            builder.constrain(momentum, upper=0.0, family=eta.family, quadratic_form=form)

    # ------------------------------------------------------------------ per call

    def reset(self, *, initial_state: RobotState) -> None:
        super().reset(initial_state=initial_state)
        self.theta_hat = np.zeros(3)
        self._last_adaptation_time = None

    def measured_errors(self, state: RobotState, reference: CentroidalReference):
        return tracking_errors(
            state.centroidal.com_position,
            state.centroidal.linear_momentum / self.mass,
            reference.com_position[0],
            reference.com_velocity[0],
            self.k1,
        )

    def extra_parameters(self, state: RobotState, reference: CentroidalReference, *, time: float):
        errors = self.measured_errors(state, reference)
        if self._last_adaptation_time is not None:
            self.theta_hat = adaptation_update(
                self.theta_hat,
                errors.z2,
                elapsed_s=time - self._last_adaptation_time,
                gain=self.config.adaptation_gain,
            )
        self._last_adaptation_time = time
        self._estimate_used = self.theta_hat.copy()
        return {
            "disturbance": self.theta_hat.copy() if self.config.predict_with_estimate else np.zeros(3),
            "vel_ref": reference.com_velocity.T,
            "acc_ref": reference.com_acceleration.T,
            "theta_hat": self.theta_hat.copy(),
        }

    def disturbance_estimate(self) -> np.ndarray:
        return self._estimate_used

    def diagnostics(self, result: NlpResult, parameters: dict[str, np.ndarray], reference) -> dict[str, Any]:
        out = super().diagnostics(result, parameters, reference)
        for name in ("slack/lyapunov", "slack/angular_momentum"):
            if name in result.values:
                out[name.replace("/", "_") + "_max"] = float(np.max(result.values[name], initial=0.0))
        return out
