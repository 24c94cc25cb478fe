"""The projection backend: sapien_sim's world without a simulator or a renderer, for fast
trials whose numbers agree with the rendered ones (docs/projected.md).

`projected_arm` (sapien_arm's options, limits, starts and ground truth; the drives as measured
on sapien_arm), `projected_camera` (sapien_camera's options; frames carry the dots as white_blobs
would measure them, with the measurement error fitted to rendered frames) and `projected_points`
(the feature stage reading them). Needs no SAPIEN.
"""

from uvs_core import hookimpl

from .arm import ProjectedArm
from .camera import ProjectedCamera
from .points import ProjectedPoints

__all__ = ["ProjectedArm", "ProjectedCamera", "ProjectedPoints", "uvs_register_stages"]


@hookimpl
def uvs_register_stages(register):
    register(ProjectedArm)
    register(ProjectedCamera)
    register(ProjectedPoints)
