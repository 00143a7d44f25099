"""The CALVIN-like tabletop as a Gymnasium environment: registration, checker, seeding, actions."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from videoworld.envs import ENV_ID, make_env
from videoworld.envs.tabletop import TabletopEnv, delta_to_relative, relative_to_delta


def test_import_is_lazy():
    """Importing the package registers the env but does not import pybullet."""
    code = f"import sys, gymnasium as gym, videoworld.envs; print({ENV_ID!r} in gym.registry, 'pybullet' in sys.modules)"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    assert out.split() == ["True", "False"]


def test_env_checker():
    from gymnasium.utils.env_checker import check_env

    env = make_env(task="open_drawer", render_mode="rgb_array", image_size=32)
    check_env(env.unwrapped, skip_render_check=False)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (32, 32, 3) and frame.dtype == np.uint8
    env.close()


def test_observation_layout_and_limit():
    env = TabletopEnv(
        task="turn_on_led",
        cameras=("static", "gripper"),
        image_size=24,
        gripper_image_size=20,
        max_episode_steps=3,
    )
    obs, info = env.reset(seed=1)
    assert obs["rgb_static"].shape == (24, 24, 3) and obs["rgb_gripper"].shape == (20, 20, 3)
    assert obs["robot_obs"].shape == (15,) and obs["scene_obs"].shape == (24,)
    assert info["instruction"] and info["task"] == "turn_on_led"
    truncated = False
    for _ in range(3):
        _, _, terminated, truncated, _ = env.step(np.zeros(7, np.float32))
    assert truncated and not terminated
    env.close()


def test_default_limit_is_calvins():
    assert TabletopEnv().max_episode_steps == 360


def test_seeded_reset_is_reproducible():
    env = TabletopEnv(task=None, cameras=("static",), image_size=32)
    runs = []
    for _ in range(2):
        obs, info = env.reset(seed=7)
        traj = [obs["scene_obs"], obs["robot_obs"], obs["rgb_static"]]
        for a in ([0.5, 0, -0.5, 0, 0, 0.3, -1], [0, 0.5, 0, 0.2, 0, 0, 1]):
            obs, *_ = env.step(np.asarray(a, np.float32))
            traj += [obs["scene_obs"], obs["robot_obs"]]
        runs.append((info["task"], info["instruction"], traj))
    assert runs[0][:2] == runs[1][:2]
    for a, b in zip(runs[0][2], runs[1][2]):
        np.testing.assert_array_equal(a, b)
    other, _ = env.reset(seed=8)
    assert not np.allclose(other["scene_obs"], runs[0][2][0])
    env.close()


def test_relative_action_convention():
    """CALVIN: xyz clipped to +-2 cm and scaled x50, Euler to +-0.05 rad and scaled x20."""
    dpos, deul, grip = relative_to_delta(np.array([1, -0.5, 2, 1, -1, 0.4, -0.3]))
    np.testing.assert_allclose(dpos, [0.02, -0.01, 0.02])
    np.testing.assert_allclose(deul, [0.05, -0.05, 0.02])
    assert grip == -1.0
    a = delta_to_relative([0.01, -0.03, 0.0], [0.025, 0.0, -0.2], 1.0)
    np.testing.assert_allclose(a, [0.5, -1, 0, 0.5, 0, -1, 1], atol=1e-6)
    env = TabletopEnv(task="open_drawer", cameras=())
    env.reset(seed=0)
    pos0, eul0 = env.target_pos.copy(), env.target_euler.copy()
    env.step(np.array([0.5, -0.25, 1.0, 0, 0, 0.4, 1], np.float32))
    np.testing.assert_allclose(env.target_pos - pos0, [0.01, -0.005, 0.02], atol=1e-9)
    np.testing.assert_allclose(env.target_euler[2] - eul0[2], 0.02, atol=1e-9)
    env.close()


def test_absolute_mode_sets_the_target():
    env = TabletopEnv(task="open_drawer", cameras=(), action_mode="absolute")
    env.reset(seed=0)
    goal = np.array([0.05, -0.15, 0.55, np.pi, 0.0, 0.3, -1.0], np.float32)
    for _ in range(40):
        obs, *_ = env.step(goal)
    np.testing.assert_allclose(obs["robot_obs"][:3], goal[:3], atol=0.01)
    assert obs["robot_obs"][14] == -1.0 and obs["robot_obs"][6] < 0.01  # gripper closed
    env.close()


def test_bad_arguments_say_what_to_do():
    with pytest.raises(KeyError, match="unknown task"):
        TabletopEnv(task="juggle")
    with pytest.raises(ValueError, match="action_mode"):
        TabletopEnv(action_mode="velocity")
    with pytest.raises(RuntimeError, match="reset"):
        TabletopEnv().step(np.zeros(7))
