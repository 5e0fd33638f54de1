"""The Table I campaign's progress bar."""

from __future__ import annotations

import sys
from typing import Any, Mapping, Sequence

from layered_locomotion.experiments.campaign import CampaignProgress


class TrialProgress:
    """tqdm bar: trials done, ETA, running success per variant."""

    def __init__(self, total: int, variants: Sequence[str], *, quiet: bool) -> None:
        self.total, self.variants, self.quiet = total, tuple(variants), quiet
        self.counts = {v: [0, 0] for v in self.variants}
        self.bar: Any = None

    def start(self, finished: Sequence[Mapping[str, Any]], pending: int) -> None:
        for record in finished:
            self._count(record)
        if self.quiet:
            return
        from tqdm import tqdm

        self.bar = tqdm(total=self.total, initial=self.total - pending, unit="trial", desc="table1",
                        file=sys.stderr, dynamic_ncols=True, smoothing=0.0)
        self._postfix()

    def _count(self, record: Mapping[str, Any]) -> None:
        counts = self.counts.setdefault(record["variant"], [0, 0])
        counts[0] += bool(record.get("success"))
        counts[1] += 1

    def _postfix(self) -> None:
        if self.bar is not None:
            self.bar.set_postfix_str(
                " ".join(f"{v} {s}/{n} ok" for v, (s, n) in self.counts.items()), refresh=True
            )

    def update(self, progress: CampaignProgress) -> None:
        record = progress.record
        self._count(record)
        if self.bar is None:
            return
        if record.get("exception"):
            first = str(record["exception"]).splitlines()[0]
            self.bar.write(f"trial {record['terrain']} {record['payload_kg']:g} kg {record['variant']} "
                           f"#{record['trial']} raised: {first}")
        self.bar.update(1)
        self._postfix()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
