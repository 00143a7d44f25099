"""The Franka Panda of the CALVIN-like tabletop: loading, inverse kinematics and control.

CALVIN (Mees et al., 2022) drives the Panda by Cartesian targets of its tool centre point (TCP,
the point between the fingertips): PyBullet inverse kinematics with a null-space rest pose turns
a target pose into joint positions, which position-controlled motors follow. The gripper is
binary: action -1 closes it, +1 opens it. ``robot_obs`` is CALVIN's 15-vector: TCP position (3),
TCP Euler angles (3, PyBullet's XYZ convention), gripper opening width (1), the 7 arm joints,
and the last gripper action (1).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

ARM_JOINTS = (0, 1, 2, 3, 4, 5, 6)
FINGER_JOINTS = (9, 10)
TCP_LINK = 11  # panda_grasptarget: 0.105 m past the hand, between the fingertips
ARM_FORCES = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
FINGER_FORCE = 40.0
FINGER_OPEN = 0.04  # per finger, metres
ROBOT_OBS_DIM = 15
LINK_RGBA = (0.92, 0.92, 0.92, 1.0)
HAND_RGBA = (0.25, 0.25, 0.28, 1.0)


@dataclass
class PandaConfig:
    """Where the Panda stands and how it is controlled.

    Attributes:
        base_pos: world position of the robot base (on its pedestal, at table height).
        base_yaw: base yaw in radians (pi/2: the robot faces +y, towards the desk).
        rest_pose: null-space rest pose of the 7 arm joints for IK (elbow up, wrist down).
        ik_iterations: PyBullet IK iterations per control step.
        position_gain: gain of the joint position motors.
    """

    base_pos: tuple[float, float, float] = (0.0, -0.52, 0.44)
    base_yaw: float = float(np.pi / 2)
    rest_pose: tuple[float, ...] = (0.0, -0.2, 0.0, -2.2, 0.0, 2.0, 0.785)
    ik_iterations: int = 20
    position_gain: float = 0.12
    lower: tuple[float, ...] = field(
        default=(-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973)
    )
    upper: tuple[float, ...] = field(
        default=(2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973)
    )


def panda_urdf(data_path: str, simple_visuals: bool = True) -> str:
    """Path of the Panda URDF from ``pybullet_data``; with ``simple_visuals`` a copy (in the temp
    folder) that draws the collision meshes (~3.5k triangles instead of ~100k): TinyRenderer time
    is dominated by the Panda's meshes, and at 64-96 px the detail is not visible anyway."""
    import hashlib
    import tempfile

    src = os.path.join(data_path, "franka_panda", "panda.urdf")
    if not simple_visuals:
        return src
    meshes = os.path.join(data_path, "franka_panda", "meshes", "collision")
    text = open(src).read()
    text = text.replace("package://meshes/visual/", meshes + "/").replace(
        "package://meshes/collision/", meshes + "/"
    )
    digest = hashlib.sha1(text.encode()).hexdigest()[:12]
    dst = os.path.join(tempfile.gettempdir(), f"videoworld_panda_{digest}.urdf")
    if not os.path.isfile(dst):
        tmp = f"{dst}.{os.getpid()}.partial"
        with open(tmp, "w") as f:
            f.write(text)
        os.replace(tmp, dst)
    return dst


class Panda:
    """A Franka Panda in a PyBullet client, driven by TCP pose targets (CALVIN's robot).

    ``ik(pos, orn)`` solves for arm joints with the null-space rest pose; ``command(joints,
    gripper)`` sets the motor targets; ``observation()`` returns CALVIN's ``robot_obs``.
    """

    def __init__(self, p, urdf_path: str, config: PandaConfig | None = None) -> None:
        self.p = p
        self.cfg = config or PandaConfig()
        orn = p.getQuaternionFromEuler((0.0, 0.0, self.cfg.base_yaw))
        self.body = p.loadURDF(
            urdf_path, self.cfg.base_pos, orn, useFixedBase=True, flags=p.URDF_USE_INERTIA_FROM_FILE
        )
        self.gripper_action = 1.0
        for j in FINGER_JOINTS:
            p.changeDynamics(self.body, j, lateralFriction=1.0)
        for link in range(-1, p.getNumJoints(self.body)):  # white arm, dark hand (easy to see)
            p.changeVisualShape(self.body, link, rgbaColor=LINK_RGBA if link < 8 else HAND_RGBA)
        self._ll = list(self.cfg.lower) + [0.0, 0.0]
        self._ul = list(self.cfg.upper) + [FINGER_OPEN, FINGER_OPEN]
        self._jr = [u - lo for u, lo in zip(self._ul, self._ll)]
        self._rest = list(self.cfg.rest_pose) + [FINGER_OPEN, FINGER_OPEN]

    def reset_joints(self, arm: np.ndarray, gripper_action: float = 1.0) -> None:
        """Teleport the arm to ``arm`` (7 joints) with the gripper open (+1) or closed (-1)."""
        width = FINGER_OPEN if gripper_action > 0 else 0.0
        for j, q in zip(ARM_JOINTS, arm):
            self.p.resetJointState(self.body, j, float(q))
        for j in FINGER_JOINTS:
            self.p.resetJointState(self.body, j, width)
        self.gripper_action = 1.0 if gripper_action > 0 else -1.0
        self.command(np.asarray(arm, dtype=float), self.gripper_action)

    def reset_tcp(self, pos, orn, gripper_action: float = 1.0, iterations: int = 6) -> None:
        """Teleport the arm so that its TCP is at ``pos``/``orn`` (IK refined from the rest pose)."""
        self.reset_joints(np.asarray(self.cfg.rest_pose), gripper_action)
        for _ in range(iterations):
            self.reset_joints(self.ik(pos, orn), gripper_action)

    def ik(self, pos, orn) -> np.ndarray:
        """Arm joints that bring the TCP to ``pos`` (xyz) with orientation ``orn`` (quaternion)."""
        rest = list(self._rest)
        dx, dy = pos[0] - self.cfg.base_pos[0], pos[1] - self.cfg.base_pos[1]
        # the base joint's rest angle faces the target, so the null space never folds the arm
        rest[0] = float((np.arctan2(dy, dx) - self.cfg.base_yaw + np.pi) % (2 * np.pi) - np.pi)
        q = self.p.calculateInverseKinematics(
            self.body,
            TCP_LINK,
            list(pos),
            list(orn),
            lowerLimits=self._ll,
            upperLimits=self._ul,
            jointRanges=self._jr,
            restPoses=rest,
            maxNumIterations=self.cfg.ik_iterations,
            residualThreshold=1e-4,
        )
        return np.clip(np.asarray(q[:7]), self.cfg.lower, self.cfg.upper)

    def command(self, arm: np.ndarray, gripper_action: float) -> None:
        """Set position targets: ``arm`` (7 joints) and the binary gripper (-1 close, +1 open)."""
        p = self.p
        p.setJointMotorControlArray(
            self.body,
            ARM_JOINTS,
            p.POSITION_CONTROL,
            targetPositions=list(map(float, arm)),
            forces=ARM_FORCES,
            positionGains=[self.cfg.position_gain] * 7,
        )
        self.gripper_action = 1.0 if gripper_action > 0 else -1.0
        width = FINGER_OPEN if self.gripper_action > 0 else 0.0
        p.setJointMotorControlArray(
            self.body,
            FINGER_JOINTS,
            p.POSITION_CONTROL,
            targetPositions=[width, width],
            forces=[FINGER_FORCE, FINGER_FORCE],
        )

    def tcp_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Current TCP position (3) and orientation quaternion (4, xyzw)."""
        state = self.p.getLinkState(self.body, TCP_LINK, computeForwardKinematics=True)
        return np.asarray(state[4]), np.asarray(state[5])

    def arm_joints(self) -> np.ndarray:
        return np.asarray([s[0] for s in self.p.getJointStates(self.body, ARM_JOINTS)])

    def gripper_width(self) -> float:
        return float(sum(s[0] for s in self.p.getJointStates(self.body, FINGER_JOINTS)))

    def observation(self) -> np.ndarray:
        """CALVIN ``robot_obs``: tcp pos (3), tcp Euler (3), gripper width, 7 joints, gripper action."""
        pos, orn = self.tcp_pose()
        euler = self.p.getEulerFromQuaternion(orn)
        return np.concatenate(
            [pos, euler, [self.gripper_width()], self.arm_joints(), [self.gripper_action]]
        ).astype(np.float32)
