"""CALVIN's task checks and the articulation mechanics of the tabletop."""

from __future__ import annotations

import numpy as np
import pytest

from videoworld.envs.tabletop import TabletopEnv
from videoworld.envs.tasks import TASK_NAMES, TASKS, instruction, tasks_in_group


@pytest.fixture(scope="module")
def env():
    e = TabletopEnv(cameras=())
    yield e
    e.close()


def _change(env, task: str, forward: bool) -> None:
    """Hand-set the state change that task ``task`` asks for (or its opposite)."""
    sc = env.scene
    if task.startswith("push_"):
        _, color, _, side = task.split("_")
        sign = (1 if side == "right" else -1) * (1 if forward else -1)
        pos, eul = sc.block_pose(color)
        sc.place_block(color, (pos[0] + sign * 0.12, pos[1]), eul[2])
    elif task.endswith("_drawer"):
        sign = (1 if task == "open_drawer" else -1) * (1 if forward else -1)
        sc.set_joint("drawer", sc.joint_pos("drawer") + sign * 0.14)
    elif task.endswith("_lightbulb"):
        on = (task == "turn_on_lightbulb") == forward
        sc.set_joint("switch", 0.08 if on else 0.0)
    else:
        sc.set_led((task == "turn_on_led") == forward)
    sc.step_physics(4)


@pytest.mark.parametrize("task", TASK_NAMES)
def test_check_fires_on_the_change_only(env, task):
    env.reset(seed=3, options={"task": task})
    assert not env.is_success(), "no change must not count as success"
    _change(env, task, forward=False)
    assert not env.is_success(), "the opposite change must not count"
    env.reset(seed=3, options={"task": task})
    _change(env, task, forward=True)
    assert env.is_success()


def test_push_needs_the_same_surface(env):
    env.reset(seed=4, options={"task": "push_red_block_right"})
    pos, _ = env.scene.block_pose("red")
    env.scene.place_block("red", (pos[0] + 0.12, pos[1]), z=pos[2] + 0.3)  # in the air
    env.scene.step_physics(2)
    assert not env.is_success()


def test_initial_states_make_tasks_possible(env):
    for seed in range(5):
        for task, want in (
            ("open_drawer", lambda s: s[1] < 0.06),
            ("close_drawer", lambda s: s[1] > 0.15),
            ("turn_on_lightbulb", lambda s: s[4] == 0),
            ("turn_off_lightbulb", lambda s: s[4] == 1),
            ("turn_on_led", lambda s: s[5] == 0),
            ("turn_off_led", lambda s: s[5] == 1),
        ):
            obs, _ = env.reset(seed=seed, options={"task": task})
            assert want(obs["scene_obs"]), (task, seed, obs["scene_obs"][:6])


def test_bulb_is_on_exactly_above_half_travel(env):
    env.reset(seed=0, options={"task": "turn_on_led"})
    sc = env.scene
    for q, on in ((0.0, False), (0.043, False), (0.045, True), (0.088, True), (0.02, False)):
        sc.set_joint("switch", q)
        sc.step_physics(2)
        assert sc.bulb_on == on and sc.scene_obs()[4] == float(on), q


def test_led_toggles_once_per_press(env):
    env.reset(seed=0, options={"task": "turn_on_led"})
    sc = env.scene
    assert not sc.led_on
    states = []
    for _ in range(2):  # two presses, each held for several control steps
        for _ in range(5):
            sc.set_joint("button", 0.016)
            sc.step_physics(1)
            states.append(sc.led_on)
        sc.step_physics(60)  # released: the spring pushes the button back
        assert sc.joint_pos("button") < 0.004
    assert states == [True] * 5 + [False] * 5


def test_drawer_and_switch_stay_where_left(env):
    env.reset(seed=0, options={"task": "turn_on_led"})
    sc = env.scene
    sc.set_joint("drawer", 0.1)
    sc.set_joint("switch", 0.03)
    sc.step_physics(240)
    assert abs(sc.joint_pos("drawer") - 0.1) < 0.005 and abs(sc.joint_pos("switch") - 0.03) < 0.005


def test_instructions_split_into_train_and_heldout():
    rng = np.random.default_rng(0)
    assert len(TASKS) == 12 and len(tasks_in_group("push")) == 6
    for t in TASKS.values():
        assert len(t.train_instructions) >= 2 and len(t.heldout_instructions) >= 2
        assert not set(t.train_instructions) & set(t.heldout_instructions)
        assert instruction(t.name, rng, "heldout") in t.heldout_instructions
