"""Paper Table I: success rate and CoM-height tracking error of both MPC
variants on the Aliengo quadruped, over randomised trials.

A stairs trial's pyramid lies on its commanded path and the trial lasts until
the command has crossed it (:func:`.grid.pyramid_stairs`); its record says
whether the robot did (``crossed``) and, for a fall, which contact made it
(``fall_cause``). A trial *succeeds* when the run completes without the simulator reporting a
fall (:attr:`RunResult.success`; MuJoCo: a robot geom other than a foot
touches the ground, or the CoM sinks below ``sim.fall_height_fraction`` of its
initial height above the feet). Its CoM-z error is the
mean absolute difference between the measured CoM height (the controller
model's CoM, payload excluded) and the planner's CoM-height reference, over
every simulator step at which a plan exists (the recorder's ``com`` and
``com_reference`` columns); cells average it over their successful trials.

Modules: :mod:`.grid` (cells, trial seeds and draws, the stairs pyramid),
:mod:`.settings` (campaign settings, a trial's overrides and config),
:mod:`.trial` (running one trial, its record), :mod:`.metrics` (CoM-z error,
per-cell aggregation), :mod:`.report` (table and plots), :mod:`.progress`
(progress bar), :mod:`.run` (:func:`run_table1`, the campaign).
"""

from layered_locomotion.experiments.table1.grid import (
    CROSS_MARGIN,
    DEFAULT_SEED,
    DEFAULT_TRIALS,
    FIRST_RISER_X,
    FORWARD_SPEED_RANGE,
    FRONT_FEET_X,
    GO_RANGE,
    MAX_LEVELS,
    MIN_LEVELS,
    PAYLOADS_KG,
    RISE_RANGE,
    TERRAINS,
    TOP_SIZE,
    VARIANTS,
    YAW_RATE_RANGE,
    PyramidPlacement,
    TrialSample,
    TrialSpec,
    commanded_path,
    crossing_on_path,
    derive_seed,
    make_specs,
    pyramid_stairs,
    record_key,
    sample_trial,
    trial_key,
)
from layered_locomotion.experiments.table1.metrics import PAPER, ComZErrors, aggregate, com_z_errors, crossed_share
from layered_locomotion.experiments.table1.report import format_table1, plot_table1
from layered_locomotion.experiments.table1.run import run_table1
from layered_locomotion.experiments.table1.settings import (
    BASE_CONFIG_CANDIDATES,
    DEFAULT_DURATION_S,
    DEFAULT_VARIANT_OVERRIDES,
    MANIFEST_INFO_KEYS,
    CampaignSettings,
    TrialJob,
    check_settings,
    default_base_config,
    merged_variant_overrides,
    start_time_of,
    trial_config,
    trial_overrides,
)
from layered_locomotion.experiments.table1.trial import (
    TIMING_FIELDS,
    crossed_pyramid,
    failure_record,
    fall_cause_record,
    ground_heights,
    run_trial,
    simulate,
)

_variant_overrides = merged_variant_overrides  # the name tests/test_campaign.py uses

__all__ = [
    "BASE_CONFIG_CANDIDATES", "CROSS_MARGIN", "CampaignSettings", "ComZErrors", "DEFAULT_DURATION_S",
    "DEFAULT_SEED", "DEFAULT_TRIALS", "DEFAULT_VARIANT_OVERRIDES", "FIRST_RISER_X", "FORWARD_SPEED_RANGE",
    "FRONT_FEET_X", "GO_RANGE", "MANIFEST_INFO_KEYS", "MAX_LEVELS", "MIN_LEVELS", "PAPER", "PAYLOADS_KG",
    "PyramidPlacement", "RISE_RANGE", "TERRAINS", "TIMING_FIELDS", "TOP_SIZE", "TrialJob", "TrialSample",
    "TrialSpec", "VARIANTS", "YAW_RATE_RANGE", "aggregate", "check_settings", "com_z_errors", "commanded_path",
    "crossed_pyramid", "crossed_share", "crossing_on_path", "default_base_config", "derive_seed",
    "failure_record", "fall_cause_record", "format_table1", "ground_heights", "make_specs",
    "merged_variant_overrides", "plot_table1", "pyramid_stairs", "record_key", "run_table1", "run_trial",
    "sample_trial", "simulate", "start_time_of", "trial_config", "trial_key", "trial_overrides",
]
