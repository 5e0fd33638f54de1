"""Periodic gaits: which feet are on the ground when."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

from layered_locomotion.exceptions import InfeasibleRequestError

TROT_OFFSETS = {"FL": 0.0, "RR": 0.0, "FR": 0.5, "RL": 0.5}
"""Phase offsets of a trot: diagonal pairs move together, half a cycle apart."""


@dataclass(frozen=True)
class PeriodicGait:
    """A periodic contact schedule.

    Each foot's phase is ``frac(frequency * (t - start_time) + offset)``; the
    foot is on the ground while its phase is below ``duty_factor`` (a cycle
    starts at touchdown). Before ``start_time`` every foot is on the ground.

    Attributes:
        offsets: contact name -> phase offset in [0, 1).
        frequency: gait frequency [Hz].
        duty_factor: fraction of the cycle each foot spends on the ground, (0, 1).
        start_time: time the gait starts [s].
    """

    offsets: Mapping[str, float]
    frequency: float
    duty_factor: float
    start_time: float = 0.0

    def __post_init__(self) -> None:
        if not self.frequency > 0:
            raise InfeasibleRequestError(f"gait frequency must be positive, got {self.frequency}")
        if not 0.0 < self.duty_factor < 1.0:
            raise InfeasibleRequestError(f"duty factor must lie in (0, 1), got {self.duty_factor}")
        for name, offset in self.offsets.items():
            if not 0.0 <= offset < 1.0:
                raise InfeasibleRequestError(f"phase offset of {name!r} must lie in [0, 1), got {offset}")

    @property
    def period(self) -> float:
        """Cycle duration [s]."""
        return 1.0 / self.frequency

    @property
    def stance_duration(self) -> float:
        return self.duty_factor * self.period

    def _cycles(self, name: str, time: float) -> float:
        """Cycles elapsed since the foot's first touchdown (may be negative)."""
        return self.frequency * (time - self.start_time) + self.offsets[name]

    def phase(self, name: str, time: float) -> float:
        """Phase of the foot at ``time`` in [0, 1) (0 at touchdown)."""
        cycles = self._cycles(name, time)
        return cycles - math.floor(cycles)

    def in_stance(self, name: str, time: float) -> bool:
        if time < self.start_time:
            return True
        cycles = self.frequency * (time - self.start_time) + self.offsets[name]  # phase(), inline: asked every call
        return cycles - math.floor(cycles) < self.duty_factor

    def stance_intervals(self, name: str, begin: float, end: float) -> list[tuple[float, float]]:
        """Stance intervals ``(touchdown, lift-off)`` [s] overlapping [begin, end],
        in time order. A stance that started before ``start_time`` (every foot
        stands until the gait starts) begins at ``-inf``."""
        t0, f, offset, duty = self.start_time, self.frequency, self.offsets[name], self.duty_factor
        stance = duty * (1.0 / f)  # stance_duration's value
        intervals: list[tuple[float, float]] = []
        if begin < t0:
            # Standing from the start until the first lift-off: at t0 if the
            # foot's phase is already past the duty factor, else later.
            first_lift = t0 + (duty - offset) / f if offset < duty else t0
            intervals.append((-math.inf, first_lift))
        cycle = math.floor(f * (max(begin, t0) - t0) + offset) - 1
        while True:
            touchdown = t0 + (cycle - offset) / f
            lift_off = touchdown + stance
            cycle += 1
            if touchdown > end:
                return intervals
            if lift_off <= begin or lift_off <= t0:  # [touchdown, lift_off) is closed-open
                continue
            if touchdown <= t0:  # the stance the gait starts in
                if not intervals:
                    intervals.append((-math.inf, lift_off))
                continue
            intervals.append((touchdown, lift_off))
