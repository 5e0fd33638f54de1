"""The CLI's help states the defaults the code uses."""

from __future__ import annotations

from layered_locomotion.cli import build_parser
from layered_locomotion.experiments import table1


def _experiment_help() -> dict[str, str]:
    parser = build_parser()
    experiment = parser._subparsers._group_actions[0].choices["experiment"]  # argparse keeps no public handle
    return {action.dest: action.help or "" for action in experiment._actions}


def test_table1_help_states_the_code_defaults():
    helps = _experiment_help()
    assert f"(default {table1.DEFAULT_DURATION_S:g})" in helps["duration"]
    assert f"(default {table1.DEFAULT_TRIALS})" in helps["trials"]
    assert f"(default {table1.DEFAULT_SEED})" in helps["seed"]
    # The base config lookup, in the order default_base_config() tries the candidates.
    named = [helps["base_config"].index(candidate) for candidate in table1.BASE_CONFIG_CANDIDATES]
    assert named == sorted(named)
