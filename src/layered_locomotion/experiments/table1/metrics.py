"""Table I's measures: a trial's CoM-z error, and the per-cell success rate and
error statistics next to the paper's numbers."""

from __future__ import annotations

from typing import Any, Mapping, NamedTuple, Sequence

import numpy as np

# Paper Table I: (terrain, payload kg) -> variant -> (success %, CoM-z error mean [m], std [m]).
PAPER: dict[tuple[str, float], dict[str, tuple[float, float, float]]] = {
    ("flat", 0.0): {"nominal": (100, 0.005, 0.004), "stable": (100, 0.002, 0.004)},
    ("flat", 10.0): {"nominal": (100, 0.043, 0.004), "stable": (100, 0.010, 0.007)},
    ("flat", 15.0): {"nominal": (64, 0.112, 0.015), "stable": (94, 0.017, 0.010)},
    ("stairs", 0.0): {"nominal": (100, 0.009, 0.009), "stable": (100, 0.006, 0.008)},
    ("stairs", 10.0): {"nominal": (92, 0.044, 0.010), "stable": (100, 0.011, 0.008)},
    ("stairs", 15.0): {"nominal": (16, 0.120, 0.025), "stable": (88, 0.019, 0.014)},
}


class ComZErrors(NamedTuple):
    """|CoM z − reference z| [m] over a trial's rows with a reference: mean,
    max, mean of the squares [m²] and the number of samples (what a std
    pooled over the samples of many trials needs)."""

    mean: float | None
    max: float | None
    square_mean: float | None
    samples: int


def com_z_errors(log: Mapping[str, np.ndarray]) -> ComZErrors:
    com, reference = np.asarray(log["com"], float), np.asarray(log["com_reference"], float)
    if com.ndim != 2 or len(com) == 0:
        return ComZErrors(None, None, None, 0)
    rows = np.isfinite(reference[:, 2]) & np.isfinite(com[:, 2])
    if not rows.any():
        return ComZErrors(None, None, None, 0)
    error = np.abs(com[rows, 2] - reference[rows, 2])
    return ComZErrors(float(np.mean(error)), float(np.max(error)), float(np.mean(error**2)), int(error.size))


def aggregate(
    records: Sequence[Mapping[str, Any]], *, payloads: Sequence[float], terrains: Sequence[str], variants: Sequence[str]
) -> list[dict[str, Any]]:
    """One entry per (payload, terrain, variant), in terrain, payload, variant
    order: trials, success rate (fraction), the stairs trials that crossed
    their pyramid (``crossings``, ``crossed_rate``; ``None`` on flat ground), CoM-z error mean (of the
    successful trials' means), two stds — ``com_z_error_std`` across the
    successful trials' means and ``com_z_error_std_pooled`` over all their
    time samples (``None`` where a record lacks the samples) — and the
    paper's numbers where it has them."""
    cells = []
    for terrain in terrains:
        for payload in payloads:
            for variant in variants:
                mine = [
                    r for r in records
                    if float(r["payload_kg"]) == float(payload) and r["terrain"] == terrain and r["variant"] == variant
                ]
                successes = [r for r in mine if r.get("success")]
                errors = np.array([r["com_z_error"] for r in successes if r.get("com_z_error") is not None], float)
                pooled = _pooled_std(successes)
                crossings = [r.get("crossed") for r in mine if r.get("crossed") is not None]
                paper = PAPER.get((terrain, float(payload)), {}).get(variant)
                cells.append({
                    "payload_kg": float(payload),
                    "terrain": terrain,
                    "variant": variant,
                    "trials": len(mine),
                    "successes": len(successes),
                    "success_rate": len(successes) / len(mine) if mine else None,
                    "com_z_error_mean": float(np.mean(errors)) if len(errors) else None,
                    "com_z_error_std": float(np.std(errors)) if len(errors) else None,
                    "com_z_error_std_pooled": pooled,
                    "exceptions": sum(1 for r in mine if r.get("exception")),
                    "crossings": sum(bool(c) for c in crossings) if crossings else None,
                    "crossed_rate": sum(bool(c) for c in crossings) / len(mine) if crossings else None,
                    "paper_success_rate": paper[0] / 100.0 if paper else None,
                    "paper_com_z_error_mean": paper[1] if paper else None,
                    "paper_com_z_error_std": paper[2] if paper else None,
                })
    return cells


def _pooled_std(records: Sequence[Mapping[str, Any]]) -> float | None:
    """Std of |CoM z error| over every time sample of ``records`` [m]."""
    if not records or any(r.get("com_z_error_square_mean") is None for r in records):
        return None
    counts = np.array([r["com_z_error_samples"] for r in records], float)
    means = np.array([r["com_z_error"] for r in records], float)
    squares = np.array([r["com_z_error_square_mean"] for r in records], float)
    total = counts.sum()
    mean = float(counts @ means / total)
    return float(np.sqrt(max(counts @ squares / total - mean**2, 0.0)))


def crossed_share(cells: Sequence[Mapping[str, Any]]) -> tuple[int, int]:
    """(trials that crossed, trials) over the cells with crossings (stairs)."""
    counted = [c for c in cells if c.get("crossings") is not None]
    return sum(c["crossings"] for c in counted), sum(c["trials"] for c in counted)
