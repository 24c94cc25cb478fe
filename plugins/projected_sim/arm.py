"""ProjectedArm: sapien_arm's driver over a ProjectedWorld (no SAPIEN): the same options, limits,
placement, start distribution, clock and ground truth, the drives replaced by their measured model."""

from __future__ import annotations

import numpy as np

from uvs_core.errors import ConfigError
from uvs_core.resources import Resources

from ..sapien_sim.arm import SapienArm
from .world import ProjectedWorld

WORLD_KEY = "projected_world"


class ProjectedArm(SapienArm):
    """sapien_arm without the simulator: the joints follow the commands through the model of
    sapien_arm's drives measured by benchmarks/sapien_step_response.py (drive.py). Steppable,
    Placeable, GroundTruthSource, RandomStarts and RealtimeSimulation as sapien_arm is; its world
    is seen by a projected_camera."""

    name = "projected_arm"

    def _connect(self, resources: Resources) -> None:
        self.world = resources.get_or_create(WORLD_KEY, lambda: ProjectedWorld(self.config.world),
                                             close=ProjectedWorld.close)
        if self._limits_option.size not in (1, self.world.n):
            raise ConfigError.at("arm.joint_velocity_limit_rad_s", f"give 1 or {self.world.n} values (the arm has "
                                 f"{self.world.n} joints), got {self._limits_option.size}")
        self._limits = np.broadcast_to(self._limits_option, (self.world.n,)).copy()
