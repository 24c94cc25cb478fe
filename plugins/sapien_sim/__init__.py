"""The SAPIEN simulation plugin: a UR5-like arm (`sapien_arm`) and its eye-in-hand camera
(`sapien_camera`) over one shared scene, with ground truth for scoring; and a camera that
renders a kinematic copy of any other arm where that arm reports it is (`sapien_mirror_camera`,
for hardware-in-the-loop runs).

Importing this package needs no SAPIEN; connecting the arm does (DependencyNotInstalled
otherwise). See geometry/scenario.py for the paper's start and desired joint positions.
"""

from uvs_core import hookimpl

from .arm import SapienArm
from .camera import SapienCamera
from .mirror_camera import SapienMirrorCamera

__all__ = ["SapienArm", "SapienCamera", "SapienMirrorCamera", "uvs_register_stages"]


@hookimpl
def uvs_register_stages(register):
    register(SapienArm)
    register(SapienCamera)
    register(SapienMirrorCamera)
