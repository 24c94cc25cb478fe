"""The live view: a run (or a recorded run directory) as a rerun recording — the camera image
with the detected and goal dots and their image paths, the feature error (log10), joint angles
and commands, cond(J_hat), and in simulation the true error and the camera's path in 3-D.

`uvs run FILE --view` streams to a viewer while the run goes (the steps and frames are queued
by the run and logged by a thread of their own, see live.py); `uvs view RUN_DIR` turns a run
directory into the same recording (from_run.py). Needs the `viewer` extra (rerun-sdk).
"""

from __future__ import annotations

import importlib
from types import ModuleType

from ..errors import DependencyNotInstalled

INSTALL_HINT = "pip install 'uvs[viewer]' (in the uvs checkout: pip install -e '.[viewer]')"


def import_rerun() -> ModuleType:
    """The rerun module, or DependencyNotInstalled naming the extra that provides it."""
    try:
        return importlib.import_module("rerun")
    except ImportError as exc:
        raise DependencyNotInstalled(f"the live view needs rerun-sdk, the `viewer` extra: {INSTALL_HINT} "
                                     f"({exc})") from None
