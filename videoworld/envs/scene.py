"""The CALVIN-like tabletop scene in PyBullet: desk, articulations, lights, blocks, cameras.

Follows the CALVIN environment (Mees et al., 2022, "CALVIN: A Benchmark for Language-Conditioned
Policy Learning for Long-Horizon Robot Manipulation Tasks"): a desk with a drawer, a sliding door,
a switch that lights a bulb when it is above half travel, a button that toggles an LED each time
it is pressed past half travel, and three 1 kg blocks (red, blue, pink; friction 0.7). Physics run
at 240 Hz. ``scene_obs`` is CALVIN's 24-vector: door, drawer, button, switch, lightbulb, LED, then
position (3) and Euler angles (3) of the red, blue and pink blocks.

The geometry is ours (``assets/desk.urdf``); only the Panda comes from ``pybullet_data``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ASSETS = Path(__file__).parent / "assets"
TABLE_Z = 0.44
SCENE_OBS_DIM = 24
BLOCKS = ("red", "blue", "pink")
BLOCK_HALF = {"red": (0.028, 0.02, 0.02), "blue": (0.02, 0.02, 0.02), "pink": (0.04, 0.02, 0.02)}
BLOCK_RGBA = {
    "red": (0.85, 0.12, 0.10, 1),
    "blue": (0.12, 0.28, 0.85, 1),
    "pink": (0.95, 0.45, 0.75, 1),
}
JOINT_RANGE = {"slide_door": 0.30, "drawer": 0.22, "button": 0.02, "switch": 0.088}
OFF_RGBA = (0.95, 0.95, 0.95, 1)
BULB_ON_RGBA = (1.0, 0.85, 0.1, 1)
LED_ON_RGBA = (0.1, 0.9, 0.2, 1)
LED_REARM = 0.4  # the button re-arms below 40% travel, so one press toggles the LED once


def import_pybullet():
    """Import pybullet with its build banner silenced (it prints on import from C)."""
    import sys

    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    import ctypes

    sys.stdout.flush()
    sys.stderr.flush()
    saved = (os.dup(1), os.dup(2))
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        import pybullet

        ctypes.CDLL(None).fflush(None)  # drop the banner from C's stdio buffers too
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        os.close(saved[0])
        os.close(saved[1])
        os.close(devnull)
    return pybullet


@dataclass
class CameraConfig:
    """A pinhole camera (CALVIN's static camera: 200x200 px, FOV 10 deg, far from the desk).

    Attributes:
        eye: camera position (world, metres).
        target: the point it looks at.
        fov: vertical field of view in degrees.
        size: image side in pixels (square images).
    """

    eye: tuple[float, float, float] = (1.5, -3.0, 5.0)
    target: tuple[float, float, float] = (0.0, -0.08, 0.42)
    fov: float = 10.0
    size: int = 64


class TabletopScene:
    """The PyBullet world of the tabletop: the desk, its articulations and lights, three blocks
    and the Panda, with CALVIN's state vectors and camera renders.

    ``step_physics(n)`` advances n physics steps at 240 Hz and runs the button/LED and
    switch/lightbulb logic after each one. ``info()`` returns the state that CALVIN's task oracle
    compares (joint positions, light states, block poses and the surfaces they rest on).
    """

    def __init__(
        self, image_size: int = 64, gripper_camera_size: int = 0, simple_visuals: bool = True
    ) -> None:
        from .robot import Panda, panda_urdf

        pb = import_pybullet()
        import pybullet_data

        self.p = pb.connect(pb.DIRECT)
        self.pb = pb
        self.static_cam = CameraConfig(size=image_size)
        self.gripper_camera_size = gripper_camera_size
        pb.setGravity(0, 0, -9.81, physicsClientId=self.p)
        pb.setTimeStep(1.0 / 240.0, physicsClientId=self.p)
        p = _Client(pb, self.p)
        self.client = p
        floor = p.createCollisionShape(pb.GEOM_BOX, halfExtents=(1.5, 1.5, 0.01))
        floor_vis = p.createVisualShape(
            pb.GEOM_BOX, halfExtents=(1.5, 1.5, 0.01), rgbaColor=(0.55, 0.55, 0.58, 1)
        )
        p.createMultiBody(0, floor, floor_vis, (0, 0, -0.01))
        ped = p.createVisualShape(
            pb.GEOM_BOX, halfExtents=(0.1, 0.1, 0.22), rgbaColor=(0.3, 0.3, 0.32, 1)
        )
        ped_col = p.createCollisionShape(pb.GEOM_BOX, halfExtents=(0.1, 0.1, 0.22))
        p.createMultiBody(0, ped_col, ped, (0.0, -0.52, 0.22))
        self.desk = p.loadURDF(str(ASSETS / "desk.urdf"), (0, 0, 0), useFixedBase=True)
        self.joint = {}
        self.link = {}
        for j in range(p.getNumJoints(self.desk)):
            info = p.getJointInfo(self.desk, j)
            self.link[info[12].decode()] = j
            if info[2] == pb.JOINT_PRISMATIC:
                self.joint[info[1].decode().removesuffix("_joint")] = j
        for name in ("slide_door", "drawer", "switch"):  # friction motors: stay where left
            p.setJointMotorControl2(
                self.desk, self.joint[name], pb.VELOCITY_CONTROL, targetVelocity=0, force=8.0
            )
        self.blocks = {}
        for name in BLOCKS:
            col = p.createCollisionShape(pb.GEOM_BOX, halfExtents=BLOCK_HALF[name])
            vis = p.createVisualShape(
                pb.GEOM_BOX, halfExtents=BLOCK_HALF[name], rgbaColor=BLOCK_RGBA[name]
            )
            body = p.createMultiBody(1.0, col, vis, (0, 0, 1))
            p.changeDynamics(body, -1, lateralFriction=0.7)
            self.blocks[name] = body
        self.robot = Panda(p, panda_urdf(pybullet_data.getDataPath(), simple_visuals))
        self.led_on = False
        self.bulb_on = False
        self.button_armed = True
        self._colors: dict[str, tuple] = {}

    # --- state ----------------------------------------------------------------------------
    def joint_pos(self, name: str) -> float:
        return float(self.client.getJointState(self.desk, self.joint[name])[0])

    def set_joint(self, name: str, q: float) -> None:
        """Teleport articulation ``name`` (slide_door, drawer, button, switch) to ``q`` metres."""
        if name not in self.joint:
            raise KeyError(f"unknown articulation {name!r}: use one of {sorted(self.joint)}")
        self.client.resetJointState(
            self.desk, self.joint[name], float(np.clip(q, 0.0, JOINT_RANGE[name]))
        )
        self._update_lights()

    def set_led(self, on: bool) -> None:
        self.led_on = bool(on)
        self._update_lights()

    def place_block(self, name: str, xy, yaw: float = 0.0, z: float | None = None) -> None:
        """Put block ``name`` at ``xy`` resting on the table top (or at height ``z``), at rest."""
        z = TABLE_Z + BLOCK_HALF[name][2] + 1e-4 if z is None else z
        orn = self.client.getQuaternionFromEuler((0, 0, yaw))
        self.client.resetBasePositionAndOrientation(self.blocks[name], (xy[0], xy[1], z), orn)
        self.client.resetBaseVelocity(self.blocks[name], (0, 0, 0), (0, 0, 0))

    def block_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        pos, orn = self.client.getBasePositionAndOrientation(self.blocks[name])
        return np.asarray(pos), np.asarray(self.client.getEulerFromQuaternion(orn))

    def link_pos(self, link: str) -> np.ndarray:
        return np.asarray(
            self.client.getLinkState(self.desk, self.link[link], computeForwardKinematics=True)[4]
        )

    def block_surfaces(self, name: str) -> frozenset:
        """The (body, link) pairs of the scene a block rests on or touches (robot excluded)."""
        contacts = self.client.getContactPoints(bodyA=self.blocks[name])
        return frozenset((c[2], c[4]) for c in contacts if c[2] != self.robot.body)

    def scene_obs(self) -> np.ndarray:
        """CALVIN ``scene_obs``: door, drawer, button, switch, bulb, LED, 3 x block (xyz, Euler)."""
        vals = [self.joint_pos(n) for n in ("slide_door", "drawer", "button", "switch")]
        vals += [float(self.bulb_on), float(self.led_on)]
        for name in BLOCKS:
            pos, euler = self.block_pose(name)
            vals += [*pos, *euler]
        return np.asarray(vals, dtype=np.float32)

    def info(self) -> dict:
        """The state CALVIN's task oracle compares between the start and now."""
        return {
            "joints": {n: self.joint_pos(n) for n in JOINT_RANGE},
            "lightbulb": self.bulb_on,
            "led": self.led_on,
            "blocks": {n: self.block_pose(n)[0] for n in BLOCKS},
            "surfaces": {n: self.block_surfaces(n) for n in BLOCKS},
        }

    # --- dynamics -------------------------------------------------------------------------
    def step_physics(self, n: int) -> None:
        """Advance ``n`` physics steps (240 Hz), with the button spring and the light logic."""
        c = self.client
        button = self.joint["button"]
        c.setJointMotorControl2(
            self.desk, button, self.pb.POSITION_CONTROL, targetPosition=0.0, force=6.0
        )
        for _ in range(n):
            c.stepSimulation()
            travel = c.getJointState(self.desk, button)[0] / JOINT_RANGE["button"]
            if self.button_armed and travel > 0.5:
                self.led_on = not self.led_on
                self.button_armed = False
            elif travel < LED_REARM:
                self.button_armed = True
        self._update_lights()

    def _update_lights(self) -> None:
        self.bulb_on = self.joint_pos("switch") > 0.5 * JOINT_RANGE["switch"]
        for link, on, rgba in (
            ("lightbulb", self.bulb_on, BULB_ON_RGBA),
            ("led", self.led_on, LED_ON_RGBA),
        ):
            color = rgba if on else OFF_RGBA
            if self._colors.get(link) != color:
                self.client.changeVisualShape(self.desk, self.link[link], rgbaColor=color)
                self._colors[link] = color

    # --- cameras --------------------------------------------------------------------------
    def render_static(self, size: int | None = None) -> np.ndarray:
        """RGB uint8 [S, S, 3] from the static camera (TinyRenderer, no shadows)."""
        cam = self.static_cam
        view = self.client.computeViewMatrix(cam.eye, cam.target, (0, 0, 1))
        return self._render(view, cam.fov, size or cam.size)

    def render_gripper(self, size: int | None = None) -> np.ndarray:
        """RGB uint8 [S, S, 3] from a camera on the hand looking along the fingers."""
        pos, orn = self.robot.tcp_pose()
        rot = np.asarray(self.client.getMatrixFromQuaternion(orn)).reshape(3, 3)
        eye = pos - 0.11 * rot[:, 2] + 0.05 * rot[:, 0]
        view = self.client.computeViewMatrix(eye, eye + rot[:, 2], -rot[:, 0])
        return self._render(view, 75.0, size or self.gripper_camera_size or 84)

    def _render(self, view, fov: float, size: int) -> np.ndarray:
        proj = self.client.computeProjectionMatrixFOV(fov, 1.0, 0.01, 10.0)
        _, _, rgba, _, _ = self.client.getCameraImage(
            size,
            size,
            view,
            proj,
            shadow=0,
            renderer=self.pb.ER_TINY_RENDERER,
            flags=self.pb.ER_NO_SEGMENTATION_MASK,
        )
        return np.asarray(rgba, dtype=np.uint8).reshape(size, size, 4)[:, :, :3].copy()

    def close(self) -> None:
        if self.p is not None and self.pb.isConnected(self.p):
            self.pb.disconnect(self.p)
        self.p = None


class _Client:
    """Binds a PyBullet module to one physics client id (so several scenes can coexist)."""

    def __init__(self, pb, client_id: int) -> None:
        self._pb = pb
        self._id = client_id

    def __getattr__(self, name: str):
        attr = getattr(self._pb, name)
        if not callable(attr):
            return attr

        def call(*args, **kwargs):
            return attr(*args, physicsClientId=self._id, **kwargs)

        return call
