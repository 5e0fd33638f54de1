"""Multi-rate timing: rates in Hz that divide the base rate exactly."""

from __future__ import annotations

from fractions import Fraction

from pydantic import Field, NonNegativeInt, PositiveFloat, model_validator

from layered_locomotion.config.layer import StrictModel
from layered_locomotion.registry import LAYERS


def exact_ratio(numerator: float, denominator: float) -> Fraction:
    """``numerator / denominator`` computed exactly from the decimal values.

    ``Fraction(str(x))`` reads the shortest decimal representation of a float, so
    ``1000 / 50`` is exactly 20 and ``1000 / 300`` is 10/3, never rounded.
    """
    return Fraction(str(numerator)) / Fraction(str(denominator))


class RatesConfig(StrictModel):
    """Firing rate of each layer [Hz]. Each must divide ``base_rate_hz`` exactly."""

    planner: PositiveFloat = 50.0
    mpc: PositiveFloat = 10.0
    wbc: PositiveFloat = 1000.0
    sim: PositiveFloat = 1000.0


class DelayConfig(StrictModel):
    """Compute latency per layer [ticks]: an output made at tick k is visible from
    tick k + delay. Zero means the output is used in the tick it was made."""

    planner: NonNegativeInt = 0
    mpc: NonNegativeInt = 0
    wbc: NonNegativeInt = 0


class ScheduleConfig(StrictModel):
    """Timing of a run.

    Attributes:
        base_rate_hz: rate of the scheduler tick [Hz].
        rates: firing rate of each layer [Hz].
        delay_ticks: output latency of each controller layer [ticks].
        duration_s: simulated duration [s]; must be a whole number of ticks.
        real_time: pace the loop to the wall clock (sleeps only; never changes
            what the controllers compute).
        seed: seed of the run's random generator.
    """

    base_rate_hz: PositiveFloat = 1000.0
    rates: RatesConfig = Field(default_factory=RatesConfig)
    delay_ticks: DelayConfig = Field(default_factory=DelayConfig)
    duration_s: PositiveFloat = 10.0
    real_time: bool = False
    seed: int = 0

    @model_validator(mode="after")
    def _check_ratios(self) -> "ScheduleConfig":
        for layer in LAYERS:
            rate = getattr(self.rates, layer)
            ratio = exact_ratio(self.base_rate_hz, rate)
            if ratio.denominator != 1:
                raise ValueError(
                    f"rates.{layer} = {rate} Hz does not divide base_rate_hz = "
                    f"{self.base_rate_hz} Hz exactly (ratio {ratio}); choose rates whose "
                    "ratio to the base rate is an integer"
                )
        ticks = exact_ratio(self.duration_s, 1.0) * Fraction(str(self.base_rate_hz))
        if ticks.denominator != 1:
            raise ValueError(
                f"duration_s = {self.duration_s} s is not a whole number of base ticks "
                f"at {self.base_rate_hz} Hz"
            )
        return self

    @property
    def base_dt(self) -> float:
        """Base tick period [s]."""
        return 1.0 / self.base_rate_hz

    def period_ticks(self, layer: str) -> int:
        """Period of ``layer`` in base ticks (exact, validated)."""
        return int(exact_ratio(self.base_rate_hz, getattr(self.rates, layer)))

    @property
    def n_ticks(self) -> int:
        """Number of base ticks in the run."""
        return int(Fraction(str(self.duration_s)) * Fraction(str(self.base_rate_hz)))

    def time_of(self, tick: int) -> float:
        """Time of ``tick`` [s], computed from the integer tick, never accumulated."""
        return tick / self.base_rate_hz
