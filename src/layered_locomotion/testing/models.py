"""Robot-model availability for tests: some models live outside the pip
packages (e.g. ergoCub under ``../shared``), and a test suite must still run
without them."""

from __future__ import annotations

import pytest

from layered_locomotion.exceptions import ModelError


def robot_available(name: str) -> bool:
    """Whether the model file of robot ``name`` can be found (not loaded)."""
    from layered_locomotion.robots import RobotDescription, find_robot_description, locate_model_file

    try:
        locate_model_file(RobotDescription.from_yaml(find_robot_description(name)).source)
    except ModelError:
        return False
    return True


def robot_param(name: str):
    """``name`` as a pytest parameter, skipped when its model file is absent."""
    return pytest.param(name, marks=pytest.mark.skipif(not robot_available(name), reason=f"{name} model absent"))
