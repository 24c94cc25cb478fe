"""Testing kit for plugin authors: a plugin-host fixture (see fixtures.py, loaded by pytest
automatically once uvs is installed), builtin_host() for a host with your plugins added, and
conformance checks every stage must pass.

    from uvs_core.testing import check_stage_class
    check_stage_class(MyEstimator)        # static contract + behaviour for pure stages
    check_arm_driver(connected_arm)      # lifecycle/contract of a live driver instance
    host = builtin_host(my_plugin)       # the built-in plugins plus yours
"""

from .conformance import check_arm_driver, check_camera_driver, check_registry, check_stage_class
from .hosts import builtin_host

__all__ = ["builtin_host", "check_arm_driver", "check_camera_driver", "check_registry", "check_stage_class"]
