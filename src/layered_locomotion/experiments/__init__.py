"""The paper's experiments, runnable from the CLI (``layered-locomotion experiment``)."""
