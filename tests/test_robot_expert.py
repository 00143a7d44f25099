"""The scripted expert solves one seeded episode of every task group (no rendering: fast).

The full measurement (100 seeded episodes per task, >= 95% each) is
``python -m data_recipes.robot_expert_eval --episodes 100``.
"""

from __future__ import annotations

import numpy as np
import pytest

from videoworld.envs.expert import ScriptedExpert, run_expert_episode
from videoworld.envs.tabletop import TabletopEnv


@pytest.mark.parametrize(
    "task",
    ["push_pink_block_left", "open_drawer", "close_drawer", "turn_on_lightbulb", "turn_off_led"],
)
def test_expert_solves_a_seeded_episode(task):
    env = TabletopEnv(task=task, cameras=())
    result = run_expert_episode(env, seed=11)
    env.close()
    assert result["success"], result
    assert result["steps"] < 200


def test_expert_actions_follow_calvins_relative_convention():
    env = TabletopEnv(task="push_blue_block_right", cameras=())
    actions = []
    result = run_expert_episode(env, seed=2, on_step=lambda obs, a, info: actions.append(a))
    env.close()
    actions = np.stack(actions)
    assert (
        result["success"] and actions.shape == (result["steps"], 7) and actions.dtype == np.float32
    )
    assert np.abs(actions).max() <= 1.0 and set(np.unique(actions[:, 6])) <= {-1.0, 1.0}


def test_expert_in_absolute_mode():
    env = TabletopEnv(task="turn_on_led", cameras=(), action_mode="absolute")
    assert run_expert_episode(env, seed=5)["success"]
    env.close()


def test_expert_needs_a_reset_env():
    with pytest.raises(RuntimeError, match="reset"):
        ScriptedExpert(TabletopEnv(task="open_drawer")).reset()
