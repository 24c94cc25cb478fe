"""markers: the corners of fiducial markers (AprilTag, ArUco) as features (feature stage), and
`uvs camera-check`, which shows what a pipeline's extractor finds on its camera's frames.

Modules: dictionaries (cv2.aruco's dictionaries by name, marker bitmaps), config (options),
detect (decoding, corner refinement), extractor (the stage), synthetic (marker images drawn
exactly, for tests), camera_check (the command).
"""

from uvs_core import hookimpl

from .config import MarkersConfig
from .extractor import Markers, MarkersReport

__all__ = ["Markers", "MarkersConfig", "MarkersReport"]


@hookimpl
def uvs_register_stages(register):
    register(Markers)


@hookimpl
def uvs_register_commands(register):
    from . import camera_check

    register("camera-check", camera_check.HELP, camera_check.add_arguments, camera_check.run)
