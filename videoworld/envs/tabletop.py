"""Gymnasium environment of the CALVIN-like tabletop (``videoworld/Tabletop-v0``).

Conventions follow CALVIN (Mees et al., 2022) as VideoWorld uses it (Ren et al., CVPR 2025,
Sec. 4.3): control at 30 Hz with 8 physics steps of 240 Hz per action, episodes of at most 360
steps, one task per episode whose success is checked against the state at the start.

Actions (``action_mode``):
    ``relative`` (CALVIN's 7-D relative convention): xyz change clipped to +-2 cm and scaled x50,
    Euler change clipped to +-0.05 rad and scaled x20, gripper -1 (close) / +1 (open); all in
    [-1, 1]. The environment scales them back and adds them to its TCP target pose.
    ``absolute``: TCP target position (3, metres), Euler angles (3, radians), gripper (1).
Observations (a ``Dict``): ``rgb_static`` (and ``rgb_gripper`` when asked for), uint8 [S, S, 3];
``robot_obs`` (15) and ``scene_obs`` (24) as CALVIN defines them.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .robot import ROBOT_OBS_DIM
from .scene import SCENE_OBS_DIM
from .tasks import TASK_NAMES, get_task, instruction, sample_initial_state

MAX_POS_STEP = 0.02  # metres: CALVIN clips the xyz change to +-2 cm and scales it by 50
MAX_ROT_STEP = 0.05  # radians: CALVIN clips the Euler change to +-0.05 rad and scales it by 20
PHYSICS_SUBSTEPS = 8  # 240 Hz physics / 30 Hz control
MAX_EPISODE_STEPS = 360
WORKSPACE_LOW = np.array([-0.50, -0.70, 0.26])
WORKSPACE_HIGH = np.array([0.55, 0.30, 0.85])
START_TCP = np.array([0.0, -0.12, 0.60])
START_NOISE = np.array([0.04, 0.04, 0.03])
START_YAW = np.pi / 2  # gripper pointing down with the last joint near its rest angle
SETTLE_STEPS = 24
CAMERAS = ("static", "gripper")
STATE_BOUND = 10.0  # metres / radians: loose finite bounds of robot_obs and scene_obs


def wrap_angle(x):
    """Wrap angles to [-pi, pi)."""
    return (np.asarray(x) + np.pi) % (2 * np.pi) - np.pi


def relative_to_delta(action: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Undo CALVIN's scaling: action in [-1, 1]^7 -> (dxyz metres, dEuler radians, gripper)."""
    a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
    return a[:3] * MAX_POS_STEP, a[3:6] * MAX_ROT_STEP, 1.0 if a[6] >= 0 else -1.0


def commanded_targets(robot_obs: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """The TCP target positions the controller held over an episode [T+1, 3] (metres): the
    reset's TCP (``robot_obs[0, :3]``; ``reset`` sets the target there), then each relative
    action's step, clipped to the workspace as :meth:`TabletopEnv.step` does. Row t+1 is the
    target after action t: CALVIN's absolute action for step t."""
    out = [np.asarray(robot_obs[0, :3], np.float64)]
    for a in actions:
        out.append(np.clip(out[-1] + relative_to_delta(a)[0], WORKSPACE_LOW, WORKSPACE_HIGH))
    return np.stack(out)


TARGET_UNIT = 0.05  # metres per unit of the oracle's target outputs (1 cm = 0.2)


def target_to_unit(pos):
    """TCP positions (metres) -> model units: the offset from ``START_TCP`` in 5 cm units (the
    workspace spans about -10..11 units in x; 1 cm weighs 0.04 in a mean squared error, about a
    relative action's error of 0.2)."""
    return (np.asarray(pos, np.float64) - START_TCP) / TARGET_UNIT


def unit_to_target(unit):
    """Inverse of :func:`target_to_unit`."""
    return np.asarray(unit, np.float64) * TARGET_UNIT + START_TCP


def delta_to_relative(dpos, deuler, gripper: float) -> np.ndarray:
    """CALVIN's scaling: clip dxyz to +-2 cm (x50) and dEuler to +-0.05 rad (x20)."""
    pos = np.clip(np.asarray(dpos) / MAX_POS_STEP, -1, 1)
    rot = np.clip(wrap_angle(deuler) / MAX_ROT_STEP, -1, 1)
    return np.concatenate([pos, rot, [1.0 if gripper >= 0 else -1.0]]).astype(np.float32)


class TabletopEnv(gym.Env):
    """CALVIN-like single-task tabletop: a Panda, a desk with drawer, switch, button, lights and
    three blocks (our PyBullet rebuild of CALVIN's scene; see :mod:`videoworld.envs.scene`).

    Args:
        task: one of the 12 task names, or None to draw a task at every reset.
        render_mode: None or "rgb_array" (the static camera).
        image_size: side in pixels of the static camera image (CALVIN: 200; CPU default 64).
        cameras: which images the observation holds: "static", "gripper", both or none (no
            images: fast, e.g. to evaluate the scripted expert).
        gripper_image_size: side of the gripper camera image (CALVIN: 84).
        action_mode: "relative" (CALVIN's scaled deltas) or "absolute" (TCP target pose).
        max_episode_steps: truncation limit (CALVIN: 360).
        instruction_split: draw instructions from the "train" or the "heldout" phrasings.
        simple_visuals: draw the Panda with its collision meshes (about 4x faster rendering;
            physics are the same either way).

    ``reset(seed=..., options=...)`` accepts ``options={"task": name}`` (this episode's task) and
    ``options={"state": dict}`` (an initial scene as made by
    :func:`~videoworld.envs.tasks.sample_initial_state`). ``info`` holds the task, its
    instruction, ``success`` and the step count; the reward is 1.0 on the success step.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        task: str | None = None,
        render_mode: str | None = None,
        image_size: int = 64,
        cameras: tuple[str, ...] = ("static",),
        gripper_image_size: int = 84,
        action_mode: str = "relative",
        max_episode_steps: int = MAX_EPISODE_STEPS,
        instruction_split: str = "train",
        simple_visuals: bool = True,
    ) -> None:
        if task is not None:
            get_task(task)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode={render_mode!r}: use None or 'rgb_array'")
        if action_mode not in ("relative", "absolute"):
            raise ValueError(f"action_mode={action_mode!r}: use 'relative' or 'absolute'")
        bad = [c for c in cameras if c not in CAMERAS]
        if bad:
            raise ValueError(f"unknown cameras {bad}: choose from {CAMERAS}")
        self.fixed_task = task
        self.render_mode = render_mode
        self.image_size = int(image_size)
        self.cameras = tuple(cameras)
        self.gripper_image_size = int(gripper_image_size)
        self.action_mode = action_mode
        self.max_episode_steps = int(max_episode_steps)
        self.instruction_split = instruction_split
        self.simple_visuals = bool(simple_visuals)
        obs = {}
        if "static" in self.cameras:
            obs["rgb_static"] = spaces.Box(0, 255, (self.image_size, self.image_size, 3), np.uint8)
        if "gripper" in self.cameras:
            s = self.gripper_image_size
            obs["rgb_gripper"] = spaces.Box(0, 255, (s, s, 3), np.uint8)
        obs["robot_obs"] = spaces.Box(-STATE_BOUND, STATE_BOUND, (ROBOT_OBS_DIM,), np.float32)
        obs["scene_obs"] = spaces.Box(-STATE_BOUND, STATE_BOUND, (SCENE_OBS_DIM,), np.float32)
        self.observation_space = spaces.Dict(obs)
        if action_mode == "relative":
            self.action_space = spaces.Box(-1.0, 1.0, (7,), np.float32)
        else:
            low = np.concatenate([WORKSPACE_LOW, [-np.pi] * 3, [-1.0]]).astype(np.float32)
            high = np.concatenate([WORKSPACE_HIGH, [np.pi] * 3, [1.0]]).astype(np.float32)
            self.action_space = spaces.Box(low, high, (7,), np.float32)
        self.scene = None  # built lazily: pybullet is imported only when the env is first reset
        self.task = task
        self.instruction = ""
        self.steps = 0
        self.target_pos = START_TCP.copy()
        self.target_euler = np.array([np.pi, 0.0, START_YAW])
        self.gripper = 1.0
        self._start_info: dict = {}
        self._last_static: np.ndarray | None = None

    # --- gym API --------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if self.scene is None:
            from .scene import TabletopScene

            self.scene = TabletopScene(
                self.image_size, self.gripper_image_size, self.simple_visuals
            )
            self._pristine = self.scene.client.saveState()
        options = options or {}
        rng = self.np_random
        task = options.get("task", self.fixed_task)
        self.task = task if task is not None else TASK_NAMES[int(rng.integers(len(TASK_NAMES)))]
        get_task(self.task)
        self.instruction = instruction(self.task, rng, self.instruction_split)
        state = options.get("state") or sample_initial_state(self.task, rng)
        self._apply_state(state)
        tcp = START_TCP + rng.uniform(-1, 1, 3) * START_NOISE
        yaw = START_YAW + float(rng.uniform(-0.2, 0.2))
        sc = self.scene
        sc.robot.reset_tcp(tcp, sc.client.getQuaternionFromEuler((np.pi, 0.0, yaw)), 1.0)
        sc.step_physics(SETTLE_STEPS)
        pos, orn = sc.robot.tcp_pose()
        self.target_pos = pos.copy()
        self.target_euler = np.asarray(sc.client.getEulerFromQuaternion(orn))
        self.gripper = 1.0
        self.steps = 0
        self._start_info = sc.info()
        return self._obs(), self._info(False)

    def step(self, action):
        if self.scene is None:
            raise RuntimeError("TabletopEnv.step called before reset(): call env.reset() first")
        action = np.asarray(action, dtype=np.float64)
        if action.shape != (7,):
            raise ValueError(f"action must have shape (7,), got {action.shape}")
        if self.action_mode == "relative":
            dpos, deuler, grip = relative_to_delta(action)
            self.target_pos = self.target_pos + dpos
            self.target_euler = wrap_angle(self.target_euler + deuler)
        else:
            self.target_pos = action[:3].copy()
            self.target_euler = wrap_angle(action[3:6])
            grip = 1.0 if action[6] >= 0 else -1.0
        self.target_pos = np.clip(self.target_pos, WORKSPACE_LOW, WORKSPACE_HIGH)
        self.gripper = grip
        sc = self.scene
        orn = sc.client.getQuaternionFromEuler(self.target_euler)
        sc.robot.command(sc.robot.ik(self.target_pos, orn), grip)
        sc.step_physics(PHYSICS_SUBSTEPS)
        self.steps += 1
        success = self.is_success()
        truncated = self.steps >= self.max_episode_steps and not success
        return self._obs(), float(success), success, truncated, self._info(success)

    def render(self):
        if self.render_mode != "rgb_array" or self.scene is None:
            return None
        if self._last_static is not None:
            return self._last_static
        return self.scene.render_static(self.image_size)

    def close(self) -> None:
        if self.scene is not None:
            self.scene.close()
            self.scene = None

    # --- helpers --------------------------------------------------------------------------
    def is_success(self) -> bool:
        """CALVIN's oracle for the current task: compare the start state with the current one."""
        return bool(get_task(self.task).check(self._start_info, self.scene.info()))

    @property
    def start_info(self) -> dict:
        return self._start_info

    def _apply_state(self, state: dict) -> None:
        sc = self.scene
        sc.client.restoreState(self._pristine)
        for name in ("slide_door", "drawer", "switch"):
            sc.set_joint(name, state[name])
        sc.set_joint("button", 0.0)
        sc.button_armed = True
        sc.set_led(state["led"])
        for name, (xy, yaw) in state["blocks"].items():
            sc.place_block(name, xy, yaw)

    def _obs(self) -> dict:
        sc = self.scene
        obs: dict[str, np.ndarray] = {}
        self._last_static = None
        if "static" in self.cameras:
            obs["rgb_static"] = self._last_static = sc.render_static(self.image_size)
        if "gripper" in self.cameras:
            obs["rgb_gripper"] = sc.render_gripper(self.gripper_image_size)
        obs["robot_obs"] = sc.robot.observation()
        obs["scene_obs"] = sc.scene_obs()
        return obs

    def _info(self, success: bool) -> dict:
        return {
            "task": self.task,
            "instruction": self.instruction,
            "success": bool(success),
            "step": self.steps,
        }
