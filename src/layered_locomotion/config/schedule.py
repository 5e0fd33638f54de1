"""Multi-rate timing: rates in Hz that divide the base rate exactly, or periods in
seconds that are a whole number of base ticks."""

from __future__ import annotations

from fractions import Fraction

from typing import Any

from pydantic import (
    Field,
    NonNegativeInt,
    PositiveFloat,
    SerializerFunctionWrapHandler,
    ValidationInfo,
    field_validator,
    model_serializer,
    model_validator,
)

from layered_locomotion.config.layer import StrictModel
from layered_locomotion.registry import LAYERS

PARALLEL_LAYERS: tuple[str, ...] = ("mpc",)
"""Layers that ``schedule.parallel`` may name."""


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


class PeriodsConfig(StrictModel):
    """Period of a layer [s], instead of its rate: for periods whose rate is not
    a finite decimal (0.15 s is 6.67 Hz). Each must be a whole number of base
    ticks, computed exactly from the decimal values (never rounded)."""

    planner: PositiveFloat | None = None
    mpc: PositiveFloat | None = None
    wbc: PositiveFloat | None = None
    sim: PositiveFloat | None = None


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
        periods: period of a layer [s], given instead of its rate (a layer is
            given in one of the two, not both).
        delay_ticks: output latency of each controller layer [ticks].
        duration_s: simulated duration [s]; must be a whole number of ticks.
        real_time: pace the loop to the wall clock (sleeps only; never changes
            what the controllers compute).
        seed: seed of the run's random generator.
        parallel: layers stepped in a worker process (on another core) instead
            of in the loop. Only the MPC, and only with ``delay_ticks.mpc >= 1``:
            its output made at tick k is consumed at tick k + delay, so the
            worker is handed the inputs of tick k and the loop waits for the
            result at tick k + delay; the run is bit-identical to the serial
            run with the same delay.
    """

    base_rate_hz: PositiveFloat = 1000.0
    rates: RatesConfig = Field(default_factory=RatesConfig)
    periods: PeriodsConfig = Field(default_factory=PeriodsConfig)
    delay_ticks: DelayConfig = Field(default_factory=DelayConfig)
    duration_s: PositiveFloat = 10.0
    real_time: bool = False
    seed: int = 0
    parallel: list[str] = Field(default_factory=list)

    @field_validator("parallel")
    @classmethod
    def _parallel_is_exact(cls, layers: list[str], info: ValidationInfo) -> list[str]:
        for layer in layers:
            if layer not in PARALLEL_LAYERS:
                raise ValueError(
                    f"{layer!r} cannot run in a worker process; only {', '.join(PARALLEL_LAYERS)} can "
                    "(its inputs are known when it fires and its output is consumed with a fixed delay)"
                )
        if len(set(layers)) != len(layers):
            raise ValueError(f"{layers}: a layer is listed twice")
        delays = info.data.get("delay_ticks")
        for layer in layers:
            # Without a delay the output is needed in the tick it is made: a worker
            # would only add a round trip, and overlap would change the result.
            if delays is not None and getattr(delays, layer) < 1:
                raise ValueError(
                    f"{layer} runs in a worker only when its output is consumed later: "
                    f"set delay_ticks.{layer} >= 1 (it is {getattr(delays, layer)}); "
                    "the output made at tick k is then used from tick k + delay"
                )
        return layers

    @model_validator(mode="before")
    @classmethod
    def _rate_or_period(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        rates, periods = data.get("rates"), data.get("periods")
        if isinstance(rates, dict) and None in rates.values():
            # ``rates.mpc: null`` drops a rate (e.g. from a file) in favour of a period.
            rates = {layer: value for layer, value in rates.items() if value is not None}
            data = {**data, "rates": rates}
        # Anything but a mapping is left to the field validation to report.
        rates_given = set(rates.model_fields_set if isinstance(rates, RatesConfig) else rates if isinstance(rates, dict) else ())
        periods = periods.model_dump() if isinstance(periods, PeriodsConfig) else periods
        periods_given = {layer for layer, value in periods.items() if value is not None} if isinstance(periods, dict) else set()
        both = sorted(rates_given & periods_given)
        if both:
            raise ValueError(f"{', '.join(both)}: give either rates.<layer> [Hz] or periods.<layer> [s], not both "
                "(`rates.<layer>: null` drops a rate)")
        return data

    @model_validator(mode="after")
    def _check_ratios(self) -> "ScheduleConfig":
        for layer in LAYERS:
            period = getattr(self.periods, layer)
            if period is not None:
                ticks = Fraction(str(period)) * Fraction(str(self.base_rate_hz))
                if ticks.denominator != 1:
                    raise ValueError(
                        f"periods.{layer} = {period} s is not a whole number of base ticks at "
                        f"base_rate_hz = {self.base_rate_hz} Hz ({float(ticks):g} ticks)"
                    )
                continue
            rate = getattr(self.rates, layer)
            ratio = exact_ratio(self.base_rate_hz, rate)
            if ratio.denominator != 1:
                raise ValueError(
                    f"rates.{layer} = {rate} Hz does not divide base_rate_hz = "
                    f"{self.base_rate_hz} Hz exactly (ratio {ratio}); choose rates whose "
                    "ratio to the base rate is an integer, or give schedule.periods"
                )
        ticks = exact_ratio(self.duration_s, 1.0) * Fraction(str(self.base_rate_hz))
        if ticks.denominator != 1:
            raise ValueError(
                f"duration_s = {self.duration_s} s is not a whole number of base ticks "
                f"at {self.base_rate_hz} Hz"
            )
        return self

    @model_serializer(mode="wrap")
    def _dump_given_form(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        # A layer given by its period is written by its period only, so that the
        # dump reads back (a rate next to it would be "both given").
        data = handler(self)
        periods = {layer: value for layer, value in data.get("periods", {}).items() if value is not None}
        data["rates"] = {layer: value for layer, value in data.get("rates", {}).items() if layer not in periods}
        data["periods"] = periods
        return data

    @property
    def base_dt(self) -> float:
        """Base tick period [s]."""
        return 1.0 / self.base_rate_hz

    def period_ticks(self, layer: str) -> int:
        """Period of ``layer`` in base ticks (exact, validated)."""
        period = getattr(self.periods, layer)
        if period is not None:
            return int(Fraction(str(period)) * Fraction(str(self.base_rate_hz)))
        return int(exact_ratio(self.base_rate_hz, getattr(self.rates, layer)))

    def rate_hz(self, layer: str) -> float:
        """Firing rate of ``layer`` [Hz], whether given as a rate or a period."""
        return self.base_rate_hz / self.period_ticks(layer)

    @property
    def n_ticks(self) -> int:
        """Number of base ticks in the run."""
        return int(Fraction(str(self.duration_s)) * Fraction(str(self.base_rate_hz)))

    def time_of(self, tick: int) -> float:
        """Time of ``tick`` [s], computed from the integer tick, never accumulated."""
        return tick / self.base_rate_hz
