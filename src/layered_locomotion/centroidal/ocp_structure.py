"""Stage-wise (optimal-control) structure of a parametric NLP.

Structure-exploiting QP solvers (HPIPM's Riccati recursion, FATROP) need the
problem written per stage ``k = 0..N``::

    variables   [x_0 u_0 x_1 u_1 ... x_N (u_N)]
    constraints [gap_0 path_0 gap_1 path_1 ... path_N]
    gap_k :     A_k x_k + B_k u_k - x_{k+1} = 0       (one row per entry of x_{k+1})
    path_k:     lower <= C_k x_k + D_k u_k <= upper

:func:`detect_structure` finds that layout from the Jacobian sparsity of any
NLP built with :class:`~layered_locomotion.centroidal.nlp.NlpBuilder`, given
only which variables are the states of each stage. Every other variable is a
control of the earliest stage whose rows it appears in; a row is a gap row of
stage ``k`` when it is an equality containing states of both ``k`` and
``k+1`` with a constant non-zero coefficient on exactly one state of ``k+1``
(it is then scaled so that coefficient is ``-1``); every other row is a path
row of the latest stage it touches. Rows that couple stages in any other way
make the structure undetectable (:class:`~layered_locomotion.exceptions.ConfigError`).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi
import numpy as np

from layered_locomotion.exceptions import ConfigError


@dataclass(frozen=True)
class OcpStructure:
    """Permutation and scaling that put an NLP in stage-wise form.

    Attributes:
        x_order: new variable ``i`` is old variable ``x_order[i]``.
        g_order: new constraint ``i`` is old constraint ``g_order[i]``.
        g_scale: factor applied to new constraint ``i`` (its old row times
            ``g_scale[i]``; gap rows get ``-1 / coefficient``, others 1).
        nx, nu, ng: states, controls and path constraints per stage (length N+1).
    """

    x_order: np.ndarray
    g_order: np.ndarray
    g_scale: np.ndarray
    nx: list[int]
    nu: list[int]
    ng: list[int]

    @property
    def horizon(self) -> int:
        return len(self.nx) - 1


def detect_structure(
    x: casadi.SX, g: casadi.SX, lbg: np.ndarray, ubg: np.ndarray, states: list[np.ndarray]
) -> OcpStructure:
    """Stage-wise layout of ``g(x)``.

    Args:
        x, g: the NLP's variables and constraints (SX column vectors).
        lbg, ubg: constraint bounds (gap rows must be equalities).
        states: for each stage ``k = 0..N``, indices in ``x`` of its states
            (the order inside a stage is kept).

    Raises:
        ConfigError: when a row or variable does not fit the layout.
    """
    n_x, n_g = x.shape[0], g.shape[0]
    n_stages = len(states)
    if n_stages < 2:
        raise ConfigError("a stage-wise structure needs at least two stages")
    jacobian = casadi.jacobian(g, x)
    rows, cols = jacobian.sparsity().get_triplet()
    rows, cols = np.asarray(rows), np.asarray(cols)
    entries = jacobian.nonzeros()

    state_stage = np.full(n_x, -1)
    for stage, indices in enumerate(states):
        indices = np.asarray(indices, dtype=int)
        if np.any(state_stage[indices] >= 0):
            raise ConfigError(f"stage {stage}: a variable is a state of two stages")
        state_stage[indices] = stage

    row_vars: list[list[int]] = [[] for _ in range(n_g)]
    row_entries: list[list[casadi.SX]] = [[] for _ in range(n_g)]
    for r, c, e in zip(rows, cols, entries):
        row_vars[r].append(int(c))
        row_entries[r].append(e)

    # Gap rows: equality, states of k and k+1, one constant coefficient on a state of k+1.
    gap_of_state: dict[int, tuple[int, float]] = {}  # state index of k+1 -> (row, coefficient)
    row_kind = np.zeros(n_g, dtype=int)  # 0 path, 1 gap
    row_stage = np.full(n_g, -1)
    for r in range(n_g):
        stages = sorted({int(state_stage[c]) for c in row_vars[r] if state_stage[c] >= 0})
        if len(stages) == 2 and stages[1] == stages[0] + 1 and lbg[r] == ubg[r]:
            later = [(c, e) for c, e in zip(row_vars[r], row_entries[r]) if state_stage[c] == stages[1]]
            if len(later) == 1 and later[0][1].is_constant() and float(later[0][1]) != 0.0:
                column = later[0][0]
                if column in gap_of_state:
                    raise ConfigError(f"state {column} has two dynamics rows ({gap_of_state[column][0]}, {r})")
                gap_of_state[column] = (r, float(later[0][1]))
                row_kind[r] = 1
                row_stage[r] = stages[0]
                continue
        if len(stages) > 1:
            raise ConfigError(
                f"constraint row {r} couples the states of stages {stages} and is not a dynamics row"
            )
        if stages:
            row_stage[r] = stages[0]
    for stage in range(1, n_stages):
        missing = [int(c) for c in states[stage] if int(c) not in gap_of_state]
        if missing:
            raise ConfigError(f"stage {stage}: states {missing[:5]} have no dynamics row")

    # Controls: the earliest stage of the rows they appear in (rows with states).
    control_stage = np.full(n_x, -1)
    for r in range(n_g):
        if row_stage[r] < 0:
            continue
        for c in row_vars[r]:
            if state_stage[c] < 0 and (control_stage[c] < 0 or row_stage[r] < control_stage[c]):
                control_stage[c] = row_stage[r]
    # Rows touching only controls take their controls' stage; still unassigned controls go to stage 0.
    for r in range(n_g):
        if row_stage[r] >= 0:
            continue
        found = {int(control_stage[c]) for c in row_vars[r] if control_stage[c] >= 0}
        if len(found) > 1:
            raise ConfigError(f"constraint row {r} couples the controls of stages {sorted(found)}")
        stage = found.pop() if found else 0
        for c in row_vars[r]:
            if control_stage[c] < 0:
                control_stage[c] = stage
        row_stage[r] = stage
    control_stage[(state_stage < 0) & (control_stage < 0)] = 0
    # Check: a path row of stage k touches only x_k, u_k; a gap row of k touches x_k, u_k, one x_{k+1}.
    for r in range(n_g):
        k = row_stage[r]
        for c in row_vars[r]:
            ok = (state_stage[c] == k or control_stage[c] == k) or (row_kind[r] == 1 and state_stage[c] == k + 1)
            if not ok:
                where = f"state of stage {state_stage[c]}" if state_stage[c] >= 0 else f"control of stage {control_stage[c]}"
                raise ConfigError(f"constraint row {r} (stage {k}) uses variable {c}, a {where}")

    x_order: list[int] = []
    g_order: list[int] = []
    g_scale: list[float] = []
    nx, nu, ng = [], [], []
    for k in range(n_stages):
        stage_states = [int(c) for c in states[k]]
        stage_controls = [int(c) for c in np.flatnonzero(control_stage == k)]
        x_order += stage_states + stage_controls
        nx.append(len(stage_states))
        nu.append(len(stage_controls))
        if k + 1 < n_stages:
            for c in states[k + 1]:
                row, coefficient = gap_of_state[int(c)]
                g_order.append(row)
                g_scale.append(-1.0 / coefficient)
        path = [r for r in range(n_g) if row_kind[r] == 0 and row_stage[r] == k]
        g_order += path
        g_scale += [1.0] * len(path)
        ng.append(len(path))
    if sorted(x_order) != list(range(n_x)) or sorted(g_order) != list(range(n_g)):
        raise ConfigError("stage-wise layout does not cover every variable and constraint once")
    return OcpStructure(
        x_order=np.asarray(x_order), g_order=np.asarray(g_order), g_scale=np.asarray(g_scale),
        nx=nx, nu=nu, ng=ng,
    )
