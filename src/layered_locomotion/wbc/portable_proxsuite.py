"""ProxSuite's portable build, so that runs are bit-identical between processes.

ProxSuite ships three builds and loads the widest the CPU supports (AVX-512,
AVX2, else SSE2). The vectorised ones give results that depend on where the
solver's own buffers land in memory (16-byte-aligned ``malloc`` blocks are
32/64-byte aligned or not, which changes the order of the vectorised sums):
the same QP, solved twice in one process, differs in its last bits about one
time in two, and a whole run then drifts by 1e-14 between processes. The SSE2
build's vectors fit the 16-byte alignment ``malloc`` always gives, so its
results do not depend on it; it costs about 10 % more per QP solve (77 -> 86
µs for a 42-variable QP here), a few percent of a whole-body controller step.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
import warnings
from types import ModuleType

_PORTABLE = "proxsuite_pywrap"


def load() -> ModuleType:
    """The ``proxsuite`` module, with its portable build if it is not imported yet.

    If ``proxsuite`` was imported before (with a vectorised build), it is
    returned as it is, with a warning: results may then differ in their last
    bits between processes.
    """
    loaded = sys.modules.get("proxsuite")
    if loaded is not None:
        build = getattr(getattr(loaded, "_submodule", None), "__name__", "")
        if build and not build.endswith("." + _PORTABLE):
            warnings.warn(
                f"proxsuite was imported before layered_locomotion's whole-body QP, with its {build} build: "
                "its results depend on memory alignment, so runs may differ in their last bits between processes",
                RuntimeWarning,
                stacklevel=2,
            )
        return loaded
    spec = importlib.util.find_spec("proxsuite")
    if spec is None or spec.loader is None:  # pragma: no cover - a dependency
        raise ImportError("proxsuite is not installed")
    module = importlib.util.module_from_spec(spec)
    sys.modules["proxsuite"] = module
    try:
        # The package picks its build from these checks while it initialises.
        instruction_set = importlib.import_module("proxsuite.instructionset")
        instruction_set.has_AVX512F = instruction_set.has_AVX2 = lambda: False
        spec.loader.exec_module(module)
    except BaseException:
        sys.modules.pop("proxsuite", None)
        sys.modules.pop("proxsuite.instructionset", None)
        raise
    return module
