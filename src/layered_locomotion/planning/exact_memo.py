"""A bounded store of values computed once per exact key.

The planners recompute the same small results at every call (a swing's
polynomial for the same ends and times, the cosine of the same heading):
keyed by the exact inputs (their bits where ``-0.0`` matters), a kept value is
the one the computation would give again. The store is emptied when full, so
a long run with ever new inputs keeps at most ``size`` values.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from typing import Generic, TypeVar

Value = TypeVar("Value")


class ExactMemo(Generic[Value]):
    """Values by exact key, at most ``size`` of them (then all forgotten)."""

    def __init__(self, size: int) -> None:
        self.size = size
        self._values: dict[Hashable, Value] = {}

    def get(self, key: Hashable, compute: Callable[[], Value]) -> Value:
        """The value kept for ``key``, else ``compute()`` kept for it."""
        value = self._values.get(key)
        if value is None:
            if len(self._values) >= self.size:
                self._values.clear()
            value = self._values[key] = compute()
        return value

    def clear(self) -> None:
        self._values.clear()

    def __len__(self) -> int:
        return len(self._values)
