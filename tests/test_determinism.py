"""One config and one seed give bit-identical time series in two processes."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent

RUN = """
import sys, numpy as np
from layered_locomotion.config import load_config
from layered_locomotion.scheduler import build_stack
config = load_config(sys.argv[1], overrides=sys.argv[3:])
result = build_stack(config).run()
assert result.completed, result.error
np.savez(sys.argv[2], **{k.replace("/", "__"): v for k, v in result.log.items()})
"""


def run_in_process(out: Path, hash_seed: str, config: str, *overrides: str) -> dict[str, np.ndarray]:
    env = {**os.environ, "PYTHONHASHSEED": hash_seed}  # different set/dict orders of strings
    subprocess.run([sys.executable, "-c", RUN, str(REPO / config), str(out), *overrides],
                   check=True, cwd=REPO, env=env, timeout=120)
    with np.load(out) as data:
        return dict(data)


def test_two_processes_give_bit_identical_time_series(tmp_path):
    # The stairs-and-payload trot: the whole stack (terrain from the seed, gait
    # planner, stable MPC, whole-body QP, MuJoCo). Before ProxSuite's portable
    # build was used, about one process in two drifted by 1e-14 from 0.55 s on.
    args = ("configs/aliengo_table1.yaml", "schedule.duration_s=0.7")
    first = run_in_process(tmp_path / "a.npz", "1", *args)
    second = run_in_process(tmp_path / "b.npz", "2", *args)
    assert first.keys() == second.keys() and len(first["time"]) == 701
    for name in first:
        np.testing.assert_array_equal(first[name], second[name], err_msg=name)


def test_the_whole_body_qp_does_not_depend_on_memory_alignment():
    # The same QP solved by solvers whose buffers land at different addresses:
    # ProxSuite's AVX builds give two different last bits here; its portable one does not.
    from layered_locomotion.wbc.qp_backends import proxsuite

    rng = np.random.default_rng(1)
    n, n_eq, n_in = 42, 18, 40
    root = rng.standard_normal((n, n))
    problem = (root @ root.T + np.eye(n), rng.standard_normal(n), rng.standard_normal((n_eq, n)),
               rng.standard_normal(n_eq), rng.standard_normal((n_in, n)), -1.0 - rng.random(n_in), np.ones(n_in))
    solvers, padding, solutions = [], [], set()
    for i in range(24):
        padding.append(np.empty(i % 7 + 1))  # move the heap
        qp = proxsuite.proxqp.dense.QP(n, n_eq, n_in)
        qp.settings.eps_abs = 1e-6
        qp.settings.verbose = False
        qp.init(*problem)
        qp.solve()
        solvers.append(qp)  # kept alive: the next solver's buffers go elsewhere
        solutions.add(np.array(qp.results.x).tobytes())
    assert len(solutions) == 1
