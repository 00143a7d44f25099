"""The CALVIN-like PyBullet tabletop of the VideoWorld reproduction and its Gymnasium env.

Importing this package registers ``videoworld/Tabletop-v0`` (keyword ``task``: one of
:data:`videoworld.envs.tasks.TASK_NAMES`, or None for a random task per episode); PyBullet is
imported only when an environment is built and reset. ``make_env(**kwargs)`` is a shortcut for
``gymnasium.make("videoworld/Tabletop-v0", **kwargs)``.
"""

from __future__ import annotations

ENV_ID = "videoworld/Tabletop-v0"


def register_envs() -> None:
    """Register ``videoworld/Tabletop-v0`` with Gymnasium (idempotent, cheap)."""
    import gymnasium as gym

    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point="videoworld.envs.tabletop:TabletopEnv")


def make_env(**kwargs):
    """``gymnasium.make("videoworld/Tabletop-v0", **kwargs)`` (e.g. ``task="open_drawer"``)."""
    import gymnasium as gym

    register_envs()
    return gym.make(ENV_ID, **kwargs)


register_envs()
