"""Zero-order-hold slots between layers."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Generic, TypeVar

T = TypeVar("T")


@dataclass(frozen=True)
class Held(Generic[T]):
    """A layer output as seen by its consumers.

    Attributes:
        value: the output.
        made_at: tick at which it was produced.
        available_at: first tick at which consumers see it (``made_at + delay``).
    """

    value: T
    made_at: int
    available_at: int

    def age(self, tick: int) -> int:
        """Ticks since the output was produced."""
        return tick - self.made_at


class Hold(Generic[T]):
    """Holds the latest available output of one layer.

    An output put at tick ``k`` with delay ``d`` becomes the held value at tick
    ``k + d`` (at once when ``d == 0``); until then the older value stays.
    """

    def __init__(self, delay_ticks: int = 0) -> None:
        if delay_ticks < 0:
            raise ValueError("delay_ticks must be >= 0")
        self.delay_ticks = delay_ticks
        self._pending: deque[Held[T]] = deque()
        self._current: Held[T] | None = None

    def put(self, value: T, *, tick: int) -> None:
        self._pending.append(Held(value, tick, tick + self.delay_ticks))
        self.advance(tick)

    def advance(self, tick: int) -> None:
        """Release the pending outputs that are due at ``tick``."""
        while self._pending and self._pending[0].available_at <= tick:
            self._current = self._pending.popleft()

    @property
    def held(self) -> Held[T] | None:
        return self._current

    @property
    def value(self) -> T | None:
        return None if self._current is None else self._current.value
