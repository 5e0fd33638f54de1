"""Adaptation to a constant unknown force on the CoM (paper §III claims).

The reduced model stands on both feet (constant CoM reference 0.53 m above the
mid-feet point) while a constant horizontal force of ``force_fraction`` of its
weight pushes the CoM from t = 0. Neither MPC models the force. The stable
variant's estimate ``θ̂`` should converge to the true force, with a bounded CoM
error; the nominal's steady CoM error is reported.

The nominal runs in its default configuration. The stable variant runs with
:data:`STABLE_OPTIONS` on top of its defaults; docs/experiments.md explains
why: with the default corner-force regularisers the MPC settles in a state
where a constant angular momentum and the freedom of ν absorb part of the
force, z2 vanishes and θ̂ stalls at about 40 % of the force. Its prediction
leaves θ̂ out, as the paper's Remark says; ``stable_predict_estimate`` is the
ablation that predicts with it (``predict_with_estimate``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from layered_locomotion.experiments.common import (
    CaseProgress,
    format_table,
    run_config_dict,
    run_parallel,
    write_table,
)
from layered_locomotion.exceptions import ConfigError
from layered_locomotion.messages import GRAVITY

MASS = 56.7
COM_HEIGHT = 0.53

STABLE_OPTIONS: dict[str, Any] = {
    # θ̂̇ = γ z2 with γ = 20: the default gains (k1 = 0.1) make z2 small.
    "adaptation_gain": 20.0,
    # No corner-force regularisers: they make holding angular momentum cheaper
    # than shifting the centre of pressure, which stalls the adaptation.
    "weights": {"force_symmetry": 0.0, "force": 0.0},
}
VARIANTS: dict[str, tuple[str, dict[str, Any]]] = {
    "nominal": ("nominal", {}),
    "stable": ("stable", STABLE_OPTIONS),
    # Ablation: the prediction includes θ̂, so the predicted closed loop is
    # ż2 = −k2 z2 + ν instead of one that undoes the compensation.
    "stable_predict_estimate": ("stable", {**STABLE_OPTIONS, "predict_with_estimate": True}),
}
"""Variant name -> (MPC kind, options over the kind's defaults)."""


def base_config(variant: str, *, force: list[float], duration_s: float) -> dict[str, Any]:
    return {
        "name": f"adaptation_{variant}",
        "robot": {"kind": "floating_mass", "mass": MASS, "friction": 0.33},
        "schedule": {
            "base_rate_hz": 1000.0,
            "rates": {"planner": 10.0, "mpc": 10.0, "wbc": 1000.0, "sim": 1000.0},
            "duration_s": duration_s,
        },
        "planner": {"kind": "footsteps", "footsteps": "builtin:stand", "com_height": COM_HEIGHT},
        "mpc": {"kind": VARIANTS[variant][0], "horizon_knots": 12, "knot_dt": 0.1, **VARIANTS[variant][1]},
        "wbc": {"kind": "passthrough"},
        "sim": {"kind": "centroidal"},
        "scenario": {"com_force": force, "com_force_start_s": 0.0},
    }


@dataclass(frozen=True)
class AdaptationJob:
    variant: str
    force: tuple[float, float, float]
    duration_s: float
    overrides: tuple[str, ...] = ()

    def __str__(self) -> str:
        return f"{self.variant} ({self.duration_s:g} s, force {self.force[0]:.1f} N)"


def run_variant(job: AdaptationJob) -> dict[str, Any]:
    variant, force, duration, overrides = job.variant, list(job.force), job.duration_s, job.overrides
    result = run_config_dict(
        base_config(variant, force=force, duration_s=duration), overrides=overrides,
        progress=CaseProgress("adaptation", job),
    )
    log = result.log
    error = np.linalg.norm(log["com"] - log["com_reference"], axis=1)
    error[~np.isfinite(error)] = 0.0  # the first row precedes the first plan
    theta_hat = log.get("mpc/theta_hat")
    final_theta = None if theta_hat is None else [float(v) for v in theta_hat[-1]]
    theta_true = np.asarray(force)
    row = {
        "variant": variant,
        "theta_true": [float(v) for v in theta_true],
        "theta_hat_final": final_theta,
        "theta_hat_relative_error": (
            None if final_theta is None else float(np.linalg.norm(np.asarray(final_theta) - theta_true) / np.linalg.norm(theta_true))
        ),
        "com_error_final": float(error[-1]),
        "com_error_max": float(np.max(error)),
        "completed": result.completed,
        "mpc_failures": int(result.fallbacks["mpc"]),
    }
    every = 10
    series = {"time": log["time"][::every], "com_error": error[::every]}
    if theta_hat is not None:
        series["theta_hat"] = theta_hat[::every]
    return {"row": row, "series": series}


def plot(path: Path, outputs: list[dict[str, Any]], force: np.ndarray) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for output in outputs:
        variant, series = output["row"]["variant"], output["series"]
        axes[0].plot(series["time"], series["com_error"], label=variant)
        if "theta_hat" in series:
            for axis, name in enumerate("xyz"):
                axes[1].plot(series["time"], series["theta_hat"][:, axis], label=f"θ̂_{name} ({variant})")
    for axis, value in enumerate(force):
        axes[1].axhline(value, color="k", ls="--", lw=0.8)
    axes[0].set_ylabel("‖CoM − reference‖ [m]")
    axes[1].set_ylabel("force [N]")
    axes[1].set_xlabel("time [s]")
    axes[0].legend()
    axes[1].legend(fontsize=8)
    variants = ", ".join(output["row"]["variant"] for output in outputs)
    figure.suptitle(f"Adaptation: constant force {force[0]:.1f} N on the CoM, unknown to the MPC — {variants}")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)


def run_adaptation(
    out_dir: Path,
    *,
    force_fraction: float = 0.10,
    duration_s: float = 30.0,
    variants: tuple[str, ...] = tuple(VARIANTS),
    overrides: dict[str, tuple[str, ...]] | None = None,
    workers: int = 2,
) -> list[dict[str, Any]]:
    """Run the variants (names of :data:`VARIANTS`; ``overrides`` per MPC
    kind), write ``results.json``/``.csv`` and ``adaptation.png``."""
    unknown = sorted(set(variants) - set(VARIANTS))
    if unknown:
        raise ConfigError(f"unknown adaptation variants {unknown}; variants are {sorted(VARIANTS)}", path="--variants")
    overrides = overrides or {}
    force = [force_fraction * MASS * float(-GRAVITY[2]), 0.0, 0.0]
    jobs = [AdaptationJob(variant, tuple(force), duration_s, tuple(overrides.get(VARIANTS[variant][0], ())))
            for variant in variants]
    outputs = run_parallel(run_variant, jobs, workers=workers, label="adaptation")
    rows = [output["row"] for output in outputs]
    write_table(out_dir, "results", rows, key="variants")
    plot(out_dir / "adaptation.png", outputs, np.asarray(force))
    print(format_table(rows, ["variant", "theta_true", "theta_hat_final", "theta_hat_relative_error", "com_error_final", "com_error_max"]))
    return rows
