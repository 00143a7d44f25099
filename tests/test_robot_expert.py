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


def test_commanded_targets_replay_the_controllers_targets():
    """The oracle's ``target`` labels: the TCP targets rebuilt from the recorded reset state and
    relative actions equal the env's own target at every step of an expert episode, including
    the steps where the pushed drawer holds the TCP back (target ahead of the TCP)."""
    from videoworld.envs.tabletop import commanded_targets, target_to_unit, unit_to_target

    env = TabletopEnv(task="open_drawer", cameras=())
    obs, acts, held = [], [], []

    def keep(o, a=None, info=None):
        obs.append(o["robot_obs"])
        held.append(env.target_pos.copy())
        if a is not None:
            acts.append(a)

    result = run_expert_episode(env, 5, on_reset=lambda o, i: keep(o), on_step=keep)
    assert result["success"]
    rebuilt = commanded_targets(np.stack(obs), np.stack(acts).astype(np.float32))
    np.testing.assert_allclose(rebuilt, np.stack(held), atol=1e-6)
    lead = np.linalg.norm(np.stack(held) - np.stack(obs)[:, :3], axis=1)
    assert lead.max() > 0.02  # the targets are not the TCP positions
    np.testing.assert_allclose(unit_to_target(target_to_unit(rebuilt)), rebuilt, atol=1e-12)
    env.close()


def test_perturbed_expert_is_pushed_off_its_path_and_recovers():
    """DART-style pushes: during a push the executed xyz is a unit-length random direction, the
    expert's own action is recorded beside it, the other steps execute the expert's action, and
    the expert still succeeds. Without pushes the two are the same action at every step."""
    from videoworld.envs.expert import Perturbation

    def rollout(rate):
        env = TabletopEnv(task="turn_on_led", cameras=())
        pairs = []
        result = run_expert_episode(
            env, 3, perturb=rate, on_step=lambda o, a, i: pairs.append((a, i["expert_action"]))
        )
        env.close()
        return result, np.stack([a for a, _ in pairs]), np.stack([e for _, e in pairs])

    result, executed, expert = rollout(0.1)
    assert result["success"]
    pushed = np.abs(executed - expert).sum(1) > 1e-6
    assert 0 < pushed.sum() < len(pushed)
    np.testing.assert_allclose(np.linalg.norm(executed[pushed, :3], axis=1), 1.0, atol=1e-6)
    np.testing.assert_array_equal(executed[pushed, 3:], expert[pushed, 3:])
    clean, executed, expert = rollout(0.0)
    assert clean["success"] and clean["steps"] < result["steps"]
    np.testing.assert_array_equal(executed, expert)
    with pytest.raises(ValueError, match="probability"):
        Perturbation(1.5, seed=0)


@pytest.mark.parametrize("task", ["push_red_block_left", "push_pink_block_right"])
def test_sync_expert_translates_whenever_it_turns(task):
    """``motion="sync"``: translation and rotation reach each waypoint together, so no step
    turns the hand on the spot, and it still solves the task. The sequential expert turns on
    the spot for 14-31 steps of a push (the hand turns to yaw pi over the block); the other
    groups' waypoints need little turning."""

    def rollout(motion):
        env = TabletopEnv(task=task, cameras=())
        acts = []
        result = run_expert_episode(
            env, seed=3, on_step=lambda o, a, i: acts.append(a), motion=motion
        )
        env.close()
        a = np.stack(acts)
        moves, turns = np.linalg.norm(a[:, :3], axis=1) > 1e-3, np.abs(a[:, 3:6]).max(1) > 1e-3
        return result, int((turns & ~moves).sum())

    sync, sync_spot_turns = rollout("sync")
    _, seq_spot_turns = rollout("sequential")
    assert sync["success"], sync
    assert sync_spot_turns == 0 and seq_spot_turns > 0, (sync_spot_turns, seq_spot_turns)


def test_unknown_expert_motion_is_refused():
    with pytest.raises(ValueError, match="sync"):
        ScriptedExpert(TabletopEnv(task="open_drawer", cameras=()), motion="fast")
