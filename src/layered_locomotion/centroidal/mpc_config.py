"""Light config shared by centroidal MPC plugins (no CasADi import)."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, NonNegativeFloat, NonNegativeInt, PositiveFloat, PositiveInt, model_validator

from layered_locomotion.config.layer import LayerConfig, StrictModel
from layered_locomotion.config.robot import Vector3
from layered_locomotion.exceptions import ConfigError

DEFAULT_IPOPT_OPTIONS: dict[str, Any] = {
    "print_time": False,
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "ipopt.linear_solver": "mumps",
}
"""nlpsol options used with IPOPT unless the config sets ``solver_options``."""


class MpcWeightsConfig(StrictModel):
    """Cost weights of the nominal centroidal MPC (per-unit-mass quantities);
    defaults are the reference implementation's. ``angular_momentum`` weighs
    the ``centroidal`` model's angular momentum, ``orientation`` (roll, pitch,
    yaw [rad]) and ``angular_velocity`` (body axes [rad/s]) the
    ``single_rigid_body`` model's state."""

    com: Vector3 = (1.0, 1.0, 2000.0)
    angular_momentum: PositiveFloat = 1e3
    contact_position: PositiveFloat = 1e3
    force_symmetry: float = Field(10.0, ge=0)
    force_rate: Vector3 = (10.0, 10.0, 10.0)
    force: float = Field(10.0, ge=0)
    force_tangential: float = Field(0.0, ge=0)
    orientation: Vector3 = (1e3, 1e3, 1e2)
    angular_velocity: Vector3 = (10.0, 10.0, 10.0)


SQP_SOLVER_NAMES = ("sqp", "sqp_rti")
"""Values of ``solver`` served by the package's own SQP (``centroidal/sqp.py``)."""


class SqpOptionsConfig(StrictModel):
    """Options of the SQP / real-time-iteration solver (``solver: sqp`` or ``sqp_rti``).

    Attributes:
        max_iterations: SQP iterations per MPC call for ``solver: sqp``
            (``sqp_rti`` always does exactly one).
        tolerance: ``sqp`` stops when the step ``‖dx‖∞`` is below it and
            the largest constraint violation below ``mpc.feasibility_tolerance``
            (problem units: m, m/s, m/s², per unit mass).
        hessian: ``gauss_newton`` (the cost's Gauss-Newton Hessian; convex
            QPs) or ``exact``: with the constraints' curvature as well. With
            the sparse QP solvers that is the exact Lagrangian Hessian (may be
            indefinite); with ``active_set`` it is the Gauss-Newton cost
            Hessian plus the multiplier-weighted curvature of the nonlinear
            rows, kept positive definite (``centroidal/dense_qp.py``). The
            stable MPC's V̇ rows are bilinear: without their curvature the SQP
            converges only linearly.
        regularization: ρ added to the Hessian's diagonal (proximal damping of
            the step; the solution is unchanged).
        qp_solver: ``piqp`` (default: PIQP called directly, persistent
            factorisation; ``qp_options`` are PIQP settings), ``active_set``
            (the package's dense dual active-set solver, warm-started: for
            ``formulation: condensed``; ``qp_options``: ``feasibility_tolerance``,
            ``max_iterations``, ``warm_start``), or a
            ``casadi.conic`` plugin: ``proxqp``, ``osqp``, ``hpipm`` (stage-wise Riccati on the layout
            detected from the problem; slow in the casadi 3.8.2 wheel),
            ``qpoases``, ``daqp``, ``qrqp``, ``highs``.
        qp_options: options merged into the ``conic`` options (e.g.
            ``{hpipm: {mode: robust}}``).
        require_convergence: ``sqp`` raises ``SolverError`` (the MPC then falls
            back) when ``max_iterations`` is reached before ``tolerance``.
        jit: JIT-compile the derivative Functions with the system C compiler.
        line_search: backtrack each step on an ℓ1 merit function (Armijo);
            without it the full QP step is taken. The stable MPC's V̇ rows are
            bilinear: full Gauss-Newton steps leave them violated by orders of
            magnitude and the iteration does not converge (docs/solvers.md).
        line_search_backtracks: at most this many halvings per step.
        restore_feasibility: dense path: when ``max_iterations`` is reached
            with constraints violated beyond ``mpc.feasibility_tolerance``, one
            more QP without the cost's gradient moves the point by the
            smallest step (in the last Hessian's norm) that satisfies the
            constraints' linearisation: rows linear in the variables (friction
            cones, contact box, eq. 17 at the first knot) then hold exactly.
            The call reports ``converged`` only if that step and the last SQP
            step are within ``tolerance`` and every row holds, else
            ``iteration_budget``.
        stationarity_tolerance: dense path: the SQP also stops, ``converged``,
            at a point where the KKT conditions hold with the last QP's
            multipliers λ: the stationarity ``‖∇f + Jᵀλ‖∞`` and the
            complementarity ``max |λ_i (g_i − bound_i)|`` below it (cost
            units) and every row within ``mpc.feasibility_tolerance``. The
            step test never stops where the cost is flat along a direction (the
            internal forces between feet on the ground): each iteration moves
            along it by ``gradient / regularization``.
    """

    max_iterations: PositiveInt = 20
    tolerance: PositiveFloat = 1e-6
    hessian: Literal["gauss_newton", "exact"] = "gauss_newton"
    regularization: NonNegativeFloat = 1e-6
    qp_solver: Literal["piqp", "active_set", "proxqp", "hpipm", "osqp", "qpoases", "daqp", "qrqp", "highs"] = "piqp"
    qp_options: dict[str, Any] = Field(default_factory=dict)
    require_convergence: bool = False
    jit: bool = False
    line_search: bool = True
    line_search_backtracks: NonNegativeInt = 6
    restore_feasibility: bool = True
    stationarity_tolerance: PositiveFloat = 1e-6


class CentroidalMpcConfig(LayerConfig):
    """Options common to centroidal MPCs.

    Attributes:
        horizon_knots: number of prediction intervals N.
        knot_dt: time between knots Δ [s].
        friction: friction coefficient of the cones (``None``: the robot's).
        contact_box_lower, contact_box_upper: bounds of the contact location
            in the nominal foot frame [m]; zeros disable step adjustment.
        weights: cost weights.
        solver: CasADi ``nlpsol`` plugin name (``ipopt``, ``sqpmethod``,
            ``fatrop``...), or ``sqp_rti`` (one SQP iteration per call: real-time
            iteration) / ``sqp`` (SQP iterated to ``sqp.tolerance``), the
            package's structure-exploiting SQP (``docs/solvers.md``).
        solver_options: options given to ``nlpsol`` as they are (merged over
            the defaults for IPOPT: silent, MUMPS); must be empty for
            ``sqp``/``sqp_rti``, whose options are ``sqp``.
        sqp: options of ``sqp`` / ``sqp_rti``.
        warm_start: start each solve from the previous solution shifted.
        formulation: ``knots`` (the published layout: states and contact
            locations at every knot, dynamics as constraints) or
            ``condensed`` (states eliminated, one location per future
            placement: the same optimum with a third of the variables;
            ``docs/solvers.md``).
        max_placements: ``condensed`` only: future placements per contact the
            horizon can hold.
        model: the prediction model's rotational part: ``centroidal``
            (angular momentum about the CoM, the humanoid papers') or
            ``single_rigid_body`` (base Euler angles and angular velocity of
            one body with the robot's composite inertia at the nominal pose:
            the paper's quadruped model; needs a simulator that measures the
            base, i.e. MuJoCo). ``centroidal/prediction_model.py``.
        feasibility_tolerance: largest constraint violation of a successful
            solve, for every solver (m, m/s, per unit mass; the V̇ row in
            its own units).
        k1, k2: diagonal gains [1/s] of the paper's coordinates change and
            feedback (``z2 = k1 z1 + ż1``, ``u_n``). The stable MPC controls
            with them; every variant logs V̇ of eq. 17 with them
            (``MpcSolution.diagnostics``), so one value serves both variants of
            a config. Defaults: the humanoid experiments' (Fig. 1).
    """

    horizon_knots: PositiveInt = 12
    knot_dt: PositiveFloat = 0.1
    friction: PositiveFloat | None = None
    contact_box_lower: Vector3 = (-0.05, -0.05, 0.0)
    contact_box_upper: Vector3 = (0.05, 0.05, 0.0)
    weights: MpcWeightsConfig = Field(default_factory=MpcWeightsConfig)
    solver: str = "ipopt"
    solver_options: dict[str, Any] = Field(default_factory=dict)
    sqp: SqpOptionsConfig = Field(default_factory=SqpOptionsConfig)
    warm_start: bool = True
    formulation: Literal["knots", "condensed"] = "knots"
    max_placements: PositiveInt = 2
    model: Literal["centroidal", "single_rigid_body"] = "centroidal"
    feasibility_tolerance: PositiveFloat = 1e-6
    k1: Vector3 = (0.1, 0.1, 0.1)
    k2: Vector3 = (0.5, 0.5, 0.5)

    @model_validator(mode="after")
    def _check_box(self) -> "CentroidalMpcConfig":
        for axis, (low, high) in enumerate(zip(self.contact_box_lower, self.contact_box_upper)):
            if low > high:
                raise ValueError(
                    f"contact_box_lower[{axis}] = {low} exceeds contact_box_upper[{axis}] = {high}"
                )
        if self.solver in SQP_SOLVER_NAMES and self.solver_options:
            raise ValueError(
                f"solver_options {sorted(self.solver_options)} are nlpsol options; solver {self.solver!r} "
                "takes its options from `sqp` (e.g. sqp.qp_solver, sqp.max_iterations)"
            )
        if self.solver == "sqp_rti" and "max_iterations" in self.sqp.model_fields_set and self.sqp.max_iterations != 1:
            raise ValueError("sqp.max_iterations applies to solver 'sqp'; 'sqp_rti' does one iteration per call")
        return self

    def check(self, stack: Any, *, layer: str) -> None:
        if self.model == "single_rigid_body":
            if not type(stack.sim).measures_base:
                raise ConfigError(
                    f"model 'single_rigid_body' needs the base orientation and angular velocity, "
                    f"which sim kind {stack.sim.kind!r} does not measure (use sim kind 'mujoco', or model 'centroidal')",
                    path=f"{layer}.model",
                )
            if not callable(getattr(stack.robot, "robot_model", None)):
                raise ConfigError(
                    "model 'single_rigid_body' takes its inertia from a full robot model (robot.kind: model)",
                    path=f"{layer}.model",
                )

    def ocp_class(self):
        """The transcription's OCP class (imports CasADi: build time only)."""
        if self.formulation == "condensed":
            from layered_locomotion.centroidal.ocp_condensed import CondensedOcp

            return CondensedOcp
        from layered_locomotion.centroidal.ocp_knots import KnotOcp

        return KnotOcp

    def ocp_options(self) -> dict[str, Any]:
        """Transcription-specific keyword arguments of :meth:`ocp_class`."""
        return {"max_placements": self.max_placements} if self.formulation == "condensed" else {}

    def prediction_model(self, context: Any):
        """The rotational prediction model (imports CasADi/Pinocchio: build time only)."""
        from layered_locomotion.centroidal import prediction_model

        return prediction_model.build_prediction_model(self.model, context)

    def sqp_settings(self):
        """Settings of :class:`~layered_locomotion.centroidal.sqp.SqpSolver`
        (imports CasADi: call at build time only)."""
        from layered_locomotion.centroidal.sqp import SqpSettings

        return SqpSettings(**self.sqp.model_dump())

    def nlpsol_options(self) -> dict[str, Any]:
        """Options handed to ``casadi.nlpsol``."""
        base = dict(DEFAULT_IPOPT_OPTIONS) if self.solver == "ipopt" else {}
        base.update(self.solver_options)
        return base
