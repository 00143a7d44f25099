"""The robot's own state as a model input ("proprioception"): CALVIN's ``robot_obs`` turned into
features for the robot oracle (:mod:`videoworld.ar.oracle`) and IDM (:mod:`videoworld.idm`) with
``proprio: true``. An observation of the robot, not a label; the tokenizer, LDM and AR never read
it. ``robot_obs`` is defined in :mod:`videoworld.envs.robot`.
"""

from __future__ import annotations

import torch

ROBOT_OBS_DIM, PROPRIO_DIM = 15, 11


def proprio_features(robot_obs: torch.Tensor) -> torch.Tensor:
    """CALVIN ``robot_obs`` [..., 15] -> [..., 11]: TCP position (x4, about unit range), sine and
    cosine of the 3 Euler angles (roll sits at +-pi, where the raw angle jumps), gripper width
    (x10) and the last gripper command. The joint angles are left out (the TCP pose fixes them)."""
    if robot_obs.shape[-1] != ROBOT_OBS_DIM:
        raise ValueError(
            f"robot_obs has {robot_obs.shape[-1]} values per step, expected CALVIN's "
            f"{ROBOT_OBS_DIM} (TabletopEnv's observation['robot_obs'])"
        )
    x = robot_obs.float()
    euler = x[..., 3:6]
    return torch.cat(
        [4 * x[..., :3], euler.sin(), euler.cos(), 10 * x[..., 6:7], x[..., 14:15]], -1
    )
