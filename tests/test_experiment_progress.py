"""fig1 and adaptation report progress within a case: one line per 10 %."""

from __future__ import annotations

import re

from layered_locomotion.experiments.adaptation import AdaptationJob, run_variant
from layered_locomotion.experiments.common import CaseProgress
from layered_locomotion.experiments.fig1 import Fig1Job, run_case


def _percents(text: str, prefix: str) -> list[int]:
    return [int(m) for m in re.findall(rf"^{re.escape(prefix)}: +(\d+) %$", text, flags=re.MULTILINE)]


def test_case_progress_prints_one_line_per_step(capsys):
    progress = CaseProgress("demo", "case x", step_percent=10)
    for done in range(7, 1001, 7):  # uneven calls: every line once, none skipped twice
        progress(done, 1000)
    progress(1000, 1000)
    assert _percents(capsys.readouterr().err, "[demo] case x") == list(range(10, 101, 10))


def test_fig1_case_reports_progress_while_it_runs(capsys):
    job = Fig1Job("a", "nominal", ("schedule.duration_s=0.5",))
    output = run_case(job)
    assert output["row"]["sim_time_s"] == 0.5
    assert _percents(capsys.readouterr().err, f"[fig1] {job}") == list(range(10, 101, 10))


def test_adaptation_variant_reports_progress_while_it_runs(capsys):
    job = AdaptationJob("stable", (55.6, 0.0, 0.0), 0.5)
    run_variant(job)
    assert _percents(capsys.readouterr().err, f"[adaptation] {job}") == list(range(10, 101, 10))
