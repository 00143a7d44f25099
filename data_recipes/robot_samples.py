"""Sample layout of the robot datasets (see "Robot data" in docs/ARCHITECTURE.md).

An episode record (from :func:`data_recipes.robot_demos.record_episode`) holds the static frames
``[T+1, S, S, 3]`` (optionally gripper frames), the T relative actions (CALVIN scaling) executed,
the expert's own T actions (they differ where the recipe's ``perturb`` pushed the arm) and the
T+1 ``robot_obs`` / ``scene_obs``. :func:`clip_samples` cuts it into the 1+H-frame clips of the
frames contract, :func:`episode_sample` keeps it whole; :func:`untile` inverts the horizontal
tiling of ``frames.png``.
"""

from __future__ import annotations

import numpy as np


def tile(frames: np.ndarray) -> np.ndarray:
    """[N, S, S, 3] -> [S, N*S, 3] (frame k in columns k*S:(k+1)*S)."""
    n, s, _, c = frames.shape
    return np.ascontiguousarray(frames.transpose(1, 0, 2, 3).reshape(s, n * s, c))


def episode_meta(ep: dict) -> dict:
    from videoworld.envs.tasks import TASKS

    keys = (
        "episode",
        "seed",
        "split",
        "task",
        "instruction",
        "instruction_split",
        "success",
        "num_steps",
    )
    return {**{k: ep[k] for k in keys}, "group": TASKS[ep["task"]].group}


def clip_samples(ep: dict, H: int = 9, frame_stride: int = 1, clip_every: int = 3) -> list[dict]:
    """The clips of one episode: 1+H frames ``frame_stride`` steps apart, one every ``clip_every`` steps."""
    span = H * frame_stride
    out = []
    for t in range(0, ep["num_steps"] - span + 1, clip_every):
        idx = list(range(t, t + span + 1, frame_stride))
        meta = {
            **episode_meta(ep),
            "step": t,
            "H": H,
            "frame_stride": frame_stride,
            "frame_steps": idx,
            "actions": _rounded(ep["actions"][t : t + span]),  # executed (the frames follow them)
            "expert_actions": _rounded(ep["expert_actions"][t : t + span]),  # the expert's own
            "robot_obs": _rounded(ep["robot_obs"][idx]),
            "scene_obs": _rounded(ep["scene_obs"][idx]),
        }
        sample = {
            "__key__": f"e{ep['episode']:06d}_t{t:04d}",
            "frames.png": tile(ep["static"][idx]),
            "meta.json": meta,
        }
        if ep["gripper"] is not None:
            sample["frames_gripper.png"] = tile(ep["gripper"][idx])
        out.append(sample)
    return out


def episode_sample(ep: dict) -> dict:
    sample = {
        "__key__": f"e{ep['episode']:06d}",
        "frames.png": tile(ep["static"]),
        "actions.npy": ep["actions"],
        "expert_actions.npy": ep["expert_actions"],
        "robot_obs.npy": ep["robot_obs"],
        "scene_obs.npy": ep["scene_obs"],
        "meta.json": episode_meta(ep),
    }
    if ep["gripper"] is not None:
        sample["frames_gripper.png"] = tile(ep["gripper"])
    return sample


def _rounded(a: np.ndarray, decimals: int = 5) -> list:
    """JSON-friendly list, rounded to 1e-5 (metres, radians): the episode .npy keep full precision."""
    return np.round(a.astype(np.float64), decimals).tolist()


def untile(strip: np.ndarray) -> np.ndarray:
    """[S, N*S, 3] -> [N, S, S, 3]: the frames of a tiled ``frames.png``."""
    s = strip.shape[0]
    if strip.shape[1] % s:
        raise ValueError(f"frames strip of shape {strip.shape} is not N square frames side by side")
    return np.ascontiguousarray(strip.reshape(s, strip.shape[1] // s, s, -1).transpose(1, 0, 2, 3))
