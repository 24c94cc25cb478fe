"""Gymnasium environments over uvs's simulation (the `gym` extra).

    import uvs_plugins.gym_env            # registers uvs/FourDots-v0
    env = gymnasium.make("uvs/FourDots-v0")
    # or, without the import: gymnasium.make("uvs_plugins.gym_env:uvs/FourDots-v0")

Registered by a register() call on import: Gymnasium 1.x no longer loads environments from the
`gymnasium.envs` entry-point group (it did up to 0.29), so an entry point would never be read.
"""

from __future__ import annotations

from uvs_core.errors import DependencyNotInstalled

INSTALL_HINT = "pip install 'uvs[gym]' (in the uvs checkout: pip install -e '.[gym]')"

try:
    import gymnasium
except ImportError as exc:
    raise DependencyNotInstalled(f"uvs_plugins.gym_env needs gymnasium, the `gym` extra: {INSTALL_HINT} "
                                 f"({exc})") from None

FOUR_DOTS_ID = "uvs/FourDots-v0"

if FOUR_DOTS_ID not in gymnasium.registry:
    gymnasium.register(id=FOUR_DOTS_ID, entry_point="uvs_plugins.gym_env.four_dots:FourDotsEnv")
