"""Scripted waypoint + IK expert for the 12 tasks (the demonstrator that makes our robot videos).

CALVIN's data are human teleoperation; we replace it with a privileged scripted expert that reads
the simulator state, plans TCP waypoints for the episode's task and follows them with CALVIN's
relative actions (at most 2 cm and 0.05 rad per 30 Hz step). Every episode randomises offsets,
speeds and heights. Strategies (they reached 72/72 in the real CALVIN): push from the far side
with a closed gripper a few mm below the block's centre and sweep about 17 cm; drawer: drop
between handle and face and pull about 17 cm (close: push the handle); switch: gripper tilted
60 deg about x, move about 10 cm along the switch axis; LED: press the button straight down.
The environment ends the episode at success, so the expert stops there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .scene import BLOCK_HALF
from .tabletop import MAX_POS_STEP, MAX_ROT_STEP, TabletopEnv, delta_to_relative, wrap_angle

MOTIONS = ("sequential", "sync")
SWITCH_AXIS = np.array([0.0, 0.5, 0.866])
SWITCH_NORMAL = np.array([0.0, -0.866, 0.5])  # out of the switch plate, towards the robot
FINGER_HALF = 0.017  # half thickness of the closed fingers across the closing axis
BUTTON_TOP = 0.03  # button cap height above its joint origin


@dataclass
class Waypoint:
    """A TCP target: position, Euler angles, gripper, speed (m/step), tolerance and patience."""

    pos: np.ndarray
    euler: np.ndarray
    gripper: float
    speed: float
    tol: float = 0.012
    patience: int = 8


class ScriptedExpert:
    """Waypoint expert for one :class:`~videoworld.envs.tabletop.TabletopEnv` episode.

    Call :meth:`reset` after ``env.reset()`` (it plans from the start state), then :meth:`act`
    each step; the returned action follows ``env.action_mode`` (CALVIN relative by default).

    ``motion`` says how a waypoint's translation and rotation share the steps: ``"sync"`` scales
    both so they arrive together (every step of a move translates), ``"sequential"`` runs each
    at its own top speed, so the hand often stops and turns on the spot for many steps.
    """

    def __init__(self, env, seed: int | None = None, motion: str = "sequential") -> None:
        if motion not in MOTIONS:
            raise ValueError(f"unknown expert motion {motion!r}: choose from {MOTIONS}")
        self.env: TabletopEnv = env.unwrapped
        self.motion = motion
        self.rng = np.random.default_rng(seed)
        self.plan: list[Waypoint] = []
        self.index = 0
        self.waited = 0
        self.steps = 0
        self.finished_at: int | None = None  # step at which the last waypoint was reached

    def reset(self) -> None:
        env = self.env
        if env.scene is None:
            raise RuntimeError(
                "ScriptedExpert.reset needs a reset environment: call env.reset() first"
            )
        planner = getattr(self, f"_plan_{_family(env.task)}")
        self.plan = planner()
        self.index = 0
        self.waited = 0
        self.steps = 0
        self.finished_at = None

    def act(self) -> np.ndarray:
        """The next action towards the current waypoint (advancing when it is reached)."""
        env = self.env
        self.steps += 1
        if self.index >= len(self.plan):
            wp = self.plan[-1]
        else:
            wp = self.plan[self.index]
        dpos = wp.pos - env.target_pos
        dist = float(np.linalg.norm(dpos))
        dang = wrap_angle(wp.euler - env.target_euler)
        at_target = dist <= wp.speed and np.all(np.abs(dang) <= MAX_ROT_STEP)
        if self.motion == "sync":  # steps left for the slower of the two, both spread over them
            n = max(dist / wp.speed, float(np.abs(dang).max()) / MAX_ROT_STEP, 1.0)
            step, deuler = dpos / n, np.clip(dang / n, -MAX_ROT_STEP, MAX_ROT_STEP)
        else:
            step = dpos if dist <= wp.speed else dpos * (wp.speed / dist)
            deuler = np.clip(dang, -MAX_ROT_STEP, MAX_ROT_STEP)
        if at_target and self.index < len(self.plan):
            tcp = env.scene.robot.tcp_pose()[0]
            self.waited += 1
            if np.linalg.norm(tcp - wp.pos) < wp.tol or self.waited > wp.patience:
                self.index += 1
                self.waited = 0
                if self.index == len(self.plan):
                    self.finished_at = self.steps
        step = np.clip(step, -MAX_POS_STEP, MAX_POS_STEP)
        if env.action_mode == "absolute":
            return np.concatenate(
                [env.target_pos + step, wrap_angle(env.target_euler + deuler), [wp.gripper]]
            ).astype(np.float32)
        return delta_to_relative(step, deuler, wp.gripper)

    # --- planners -------------------------------------------------------------------------
    def _u(self, lo: float, hi: float) -> float:
        return float(self.rng.uniform(lo, hi))

    def _down(self, yaw: float) -> np.ndarray:
        return np.array([np.pi, 0.0, yaw])

    def _tilted(self, yaw: float, tilt: float) -> np.ndarray:
        """Euler of the gripper pointing down with ``yaw``, then tilted by ``tilt`` about world x."""
        c = self.env.scene.client
        down = c.getQuaternionFromEuler((np.pi, 0.0, yaw))
        tilt_q = c.getQuaternionFromEuler((tilt, 0.0, 0.0))
        _, q = c.multiplyTransforms((0, 0, 0), tilt_q, (0, 0, 0), down)
        return np.asarray(c.getEulerFromQuaternion(q))

    def _fast(self) -> float:
        return self._u(0.012, 0.02)

    def _slow(self) -> float:
        return self._u(0.006, 0.012)

    def _plan_push(self) -> list[Waypoint]:
        env = self.env
        _, color, _, side = env.task.split("_")
        sign = 1.0 if side == "right" else -1.0
        pos, euler = env.scene.block_pose(color)
        a, b, _ = BLOCK_HALF[color]
        half_x = abs(np.cos(euler[2])) * a + abs(np.sin(euler[2])) * b
        x0 = pos[0] - sign * (half_x + FINGER_HALF + self._u(0.015, 0.03))
        y = pos[1] + self._u(-0.01, 0.01)
        z = pos[2] - self._u(0.003, 0.007)
        # yaw pi: the closed fingers' wide side leads and the last joint stays far from its limits
        rot = self._down(np.pi + self._u(-0.3, 0.3))
        sweep = self._u(0.17, 0.20)
        return [
            Waypoint(
                np.array([x0, y, z + self._u(0.07, 0.12)]), rot, -1.0, self._fast(), tol=0.015
            ),
            Waypoint(np.array([x0, y, z]), rot, -1.0, self._slow(), tol=0.006, patience=12),
            Waypoint(
                np.array([x0 + sign * sweep, y, z]), rot, -1.0, self._u(0.008, 0.014), patience=6
            ),
            Waypoint(np.array([x0 + sign * sweep, y, z + 0.1]), rot, -1.0, self._fast()),
        ]

    def _plan_drawer(self) -> list[Waypoint]:
        env = self.env
        h = env.scene.link_pos("drawer_handle")
        rot = self._down(np.pi / 2 + self._u(-0.08, 0.08))
        if env.task == "open_drawer":
            x = h[0] + self._u(-0.025, 0.025)  # between the two stand-offs of the handle
            y = h[1] + 0.008 + 0.025 + self._u(-0.003, 0.003)  # middle of the handle-face gap
            z = h[2] + self._u(-0.006, 0.002)
            pull = self._u(0.16, 0.19)
            return [
                Waypoint(
                    np.array([x, y, z + self._u(0.10, 0.14)]), rot, -1.0, self._fast(), tol=0.01
                ),
                Waypoint(np.array([x, y, z]), rot, -1.0, self._slow(), tol=0.005, patience=12),
                Waypoint(np.array([x, y - pull, z]), rot, -1.0, self._slow(), patience=6),
                Waypoint(np.array([x, y - pull, z + 0.1]), rot, -1.0, self._fast()),
            ]
        # close: push the drawer face to the right of the handle (easier to reach than the bar)
        face_y = h[1] + 0.058
        gap = FINGER_HALF + self._u(0.01, 0.02)
        x = h[0] + self._u(0.105, 0.13)
        y = face_y - gap
        z = h[2] - self._u(0.01, 0.03)
        push = gap + env.scene.joint_pos("drawer") + self._u(0.0, 0.02)  # until the drawer is shut
        return [
            Waypoint(np.array([x, y, z + self._u(0.08, 0.12)]), rot, -1.0, self._fast(), tol=0.01),
            Waypoint(np.array([x, y, z]), rot, -1.0, self._slow(), tol=0.006, patience=12),
            Waypoint(np.array([x, y + push, z]), rot, -1.0, self._slow(), patience=6),
            Waypoint(np.array([x, y + push, z + 0.08]), rot, -1.0, self._fast()),
        ]

    def _plan_lightbulb(self) -> list[Waypoint]:
        env = self.env
        sc = env.scene
        state = sc.client.getLinkState(sc.desk, sc.link["switch"], computeForwardKinematics=True)
        frame, orn = np.asarray(state[4]), state[5]
        rot_m = np.asarray(sc.client.getMatrixFromQuaternion(orn)).reshape(3, 3)
        handle = frame + rot_m @ np.array([0.0, -0.044, 0.03])
        rot = self._tilted(np.pi / 2 + self._u(-0.08, 0.08), np.deg2rad(60.0 + self._u(-4, 4)))
        sign = 1.0 if env.task == "turn_on_lightbulb" else -1.0
        depth = self._u(-0.004, 0.004)
        start = handle - sign * SWITCH_AXIS * (0.01 + FINGER_HALF + self._u(0.006, 0.012))
        start = start + SWITCH_NORMAL * depth + np.array([self._u(-0.015, 0.015), 0, 0])
        travel = self._u(0.10, 0.11)
        out = SWITCH_NORMAL * self._u(0.06, 0.09)
        end = start + sign * SWITCH_AXIS * travel
        return [
            Waypoint(start + out, rot, -1.0, self._fast(), tol=0.01, patience=20),
            Waypoint(start, rot, -1.0, self._slow(), tol=0.006, patience=12),
            Waypoint(end, rot, -1.0, self._slow(), patience=6),
            Waypoint(end + out, rot, -1.0, self._fast()),
        ]

    def _plan_led(self) -> list[Waypoint]:
        env = self.env
        sc = env.scene
        top = sc.client.getLinkState(sc.desk, sc.link["button"], computeForwardKinematics=True)[4]
        top = np.asarray(top) + np.array(
            [self._u(-0.008, 0.008), self._u(-0.008, 0.008), BUTTON_TOP]
        )
        rot = self._down(np.pi / 2 + self._u(-0.3, 0.3))
        press = top - np.array(
            [0, 0, 0.02 - 0.011 + self._u(0.0, 0.004)]
        )  # fingertips 11 mm below the TCP
        above = top + np.array([0, 0, self._u(0.05, 0.1)])
        return [
            Waypoint(above, rot, -1.0, self._fast(), tol=0.01),
            Waypoint(press, rot, -1.0, self._slow(), tol=0.004, patience=10),
            Waypoint(above, rot, -1.0, self._fast()),
        ]


def _family(task: str) -> str:
    if task.startswith("push_"):
        return "push"
    if task.endswith("_drawer"):
        return "drawer"
    return "lightbulb" if task.endswith("_lightbulb") else "led"


class Perturbation:
    """DART-style disturbances of the expert's execution (Laskey et al., 2017, "DART: Noise
    Injection for Robust Imitation Learning"): a cloned policy drifts off the expert's path, and
    clean demonstrations never show how to come back. Each step, with probability ``rate`` (when
    none is running), a push starts: for ``steps`` (uniform in the range) control steps the
    executed xyz is a fixed random direction of length ``size`` (relative units, 1 = 2 cm)
    instead of the expert's. The expert keeps planning from the env's target, so it steers back
    once the push ends; its own action at every step is the label a cloned policy learns.
    """

    def __init__(
        self, rate: float, seed: int, steps: tuple[int, int] = (3, 8), size: float = 1.0
    ) -> None:
        if not 0.0 <= rate <= 1.0:
            raise ValueError(f"perturbation rate must be a probability in [0, 1], got {rate}")
        self.rate, self.steps, self.size = rate, steps, size
        self.rng = np.random.default_rng(seed)
        self.left, self.push = 0, np.zeros(3)

    def __call__(self, action: np.ndarray) -> np.ndarray:
        """The expert's relative action -> the executed one."""
        if self.left == 0 and self.rate > 0 and self.rng.random() < self.rate:
            d = self.rng.normal(size=3)
            self.push = self.size * d / np.linalg.norm(d)
            self.left = int(self.rng.integers(self.steps[0], self.steps[1] + 1))
        if self.left == 0:
            return action
        self.left -= 1
        out = np.array(action, dtype=np.float32, copy=True)
        out[:3] = self.push
        return out


def run_expert_episode(
    env,
    seed: int,
    expert_seed: int | None = None,
    options: dict | None = None,
    on_reset=None,
    on_step=None,
    give_up: int | None = None,
    perturb: float = 0.0,
    motion: str = "sequential",
) -> dict:
    """Reset ``env`` with ``seed``, roll the expert out until success or truncation.

    ``on_reset(obs, info)`` is called after the reset and ``on_step(obs, action, info)`` after
    every step (e.g. to record frames), with the executed action; ``info["expert_action"]`` is
    the expert's own (they differ only during a :class:`Perturbation`, of rate ``perturb``,
    relative actions only). With ``give_up``, the episode also stops (as a failure) that many
    steps after the expert finished its plan without success, which saves rendering hopeless
    episodes. ``motion`` is the expert's (:class:`ScriptedExpert`). Returns ``{"success",
    "steps", "task", "instruction"}``.
    """
    obs, info = env.reset(seed=seed, options=options)
    if on_reset is not None:
        on_reset(obs, info)
    expert = ScriptedExpert(env, seed if expert_seed is None else expert_seed, motion)
    expert.reset()
    if perturb > 0 and env.unwrapped.action_mode != "relative":
        raise ValueError("perturb needs the env's relative actions (action_mode='relative')")
    disturb = Perturbation(perturb, seed + 7_777_777)
    steps, success = 0, False
    while True:
        action = expert.act()
        executed = disturb(action)
        obs, _, terminated, truncated, info = env.step(executed)
        info["expert_action"] = action
        steps += 1
        if on_step is not None:
            on_step(obs, executed, info)
        done_for = steps - expert.finished_at if expert.finished_at is not None else -1
        if terminated or truncated or (give_up is not None and done_for >= give_up):
            success = bool(info["success"])
            break
    return {
        "success": success,
        "steps": steps,
        "task": info["task"],
        "instruction": info["instruction"],
    }
