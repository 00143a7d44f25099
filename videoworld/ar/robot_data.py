"""Robot data for the AR transformer: K-step histories of frame tokens, LDM codes and instructions.

VideoWorld's robot sequence (paper Sec. 3.3 / 4.3, release layout) is, per time step,
``[instruction] <im_start> [frame tokens] <im_end> <act_start> [H codes] <act_end>`` over a
history of K steps (:class:`videoworld.ar.vocab.RobotLayout`). Step k of a history is the clip
``e{episode}_t{t_k}`` of ``data/robot/frames`` (through its exports): its frame is ``tokens.npy[0]``
(the clip's first frame x_{t_k}) and its codes are ``codes.npy`` (z^1..z^H of the clip, which
describe x_{t_k} -> x_{t_k+1} -> ...). Consecutive clips of an episode make consecutive steps, so
the history's time step is the recipe's ``clip_every``; the closed loop
(:mod:`videoworld.evaluate.robot_agent`) steps the env once per AR step, hence the robot AR
configs need frames written with ``--clip-every 1`` (checked here, ``require_dense``).

Label-free: the shards read are ``tokens.npy`` and ``codes.npy`` only. The instruction (text
conditioning, allowed) comes from ``data/robot/episodes/<split>/`` ``meta.json``, of which only
the ``instruction`` field is kept; actions are never read. :class:`OracleRobotData` (the
action-supervised baseline of :mod:`videoworld.ar.oracle`) adds ``meta.json`` of the clips and
is not label-free.

Batches: ``tokens`` int64 [B, K, h, w], ``codes`` int64 [B, K, H] (``ldm: codes``),
``instruction`` list[str]; the oracle adds ``actions`` float32 [B, K, 7] (``[B, K, chunk, 7]``)
and, with ``proprio``, ``robot_obs`` float32 [B, K, 15].
"""

from __future__ import annotations

import json
import random
import tarfile
from collections.abc import Iterator
from functools import partial
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch
import webdataset as wds
from webdataset.tariterators import tarfile_samples

from videoworld.data.datamodule import ShardDataModule, _decode_members, _zip_sources, wanted_all
from videoworld.data.shards import list_shards


def episode_of(key: str) -> int:
    """``e000012_t0042`` -> 12."""
    return int(key.split("_", 1)[0][1:])


def step_of(key: str) -> int:
    """``e000012_t0042`` -> 42."""
    return int(key.rsplit("_t", 1)[1])


def _shard_episode_counts(shard: Path) -> list[int]:
    """Clips per episode of one shard, in order (tar headers only)."""
    counts: dict[int, int] = {}
    with tarfile.open(shard) as tar:
        for name in tar.getnames():
            if name.endswith(".tokens.npy"):
                ep = episode_of(name.split(".", 1)[0])
                counts[ep] = counts.get(ep, 0) + 1
    return list(counts.values())


def windows_in(clips: int, steps: int, every: int) -> int:
    """Number of K-step windows of an episode with ``clips`` clips (one every ``every`` clips)."""
    return 0 if clips < steps else (clips - steps) // every + 1


def _windows(samples: Iterator[dict], steps: int, every: int) -> Iterator[dict]:
    """Group the (episode-ordered) clips of a shard by episode and yield K-step windows."""
    current: list[dict] = []

    def flush():
        for start in range(0, len(current) - steps + 1, every):
            part = current[start : start + steps]
            yield {
                "__key__": part[0]["__key__"],
                "__shard__": part[0]["__shard__"],
                "__index__": part[0]["__index__"],
                "parts": part,
            }

    for s in samples:
        if current and episode_of(s["__key__"]) != episode_of(current[-1]["__key__"]):
            yield from flush()
            current = []
        current.append(s)
    yield from flush()


def read_instructions(episodes_dir: Path) -> dict[int, str]:
    """Episode id -> instruction, from ``meta.json`` of the episodes shards (nothing else kept)."""
    out: dict[int, str] = {}
    shards = list_shards(episodes_dir)
    if not shards:
        raise FileNotFoundError(
            f"no episode shards in {episodes_dir}: run 'make data DOMAIN=robot' "
            f"(data_recipes/robot_demos.py writes frames/ and episodes/ together)"
        )
    for shard in shards:
        for s in tarfile_samples(
            [{"url": str(shard)}], select_files=lambda f: f.endswith("meta.json")
        ):
            out[episode_of(s["__key__"] + "_t0")] = json.loads(s["meta.json"])["instruction"]
    return out


def read_targets(episodes_dir: Path) -> dict[int, np.ndarray]:
    """Episode id -> the controller's TCP targets [T+1, 3] (:func:`commanded_targets` of its
    ``robot_obs.npy`` and ``actions.npy``): labels of the oracle's ``action_space: target``."""
    from videoworld.data.shards import decode_member
    from videoworld.envs.tabletop import commanded_targets

    out: dict[int, np.ndarray] = {}
    wanted = ("actions.npy", "robot_obs.npy")
    for shard in list_shards(episodes_dir):
        for s in tarfile_samples([{"url": str(shard)}], select_files=lambda f: f.endswith(wanted)):
            obs, acts = (decode_member(m, s[m]) for m in ("robot_obs.npy", "actions.npy"))
            out[episode_of(s["__key__"] + "_t0")] = commanded_targets(obs, acts)
    if not out:
        raise FileNotFoundError(
            f"no episode shards in {episodes_dir}: run 'make data DOMAIN=robot'"
        )
    return out


ACTION_SPACES = ("relative", "target")  # the oracle's xyz: CALVIN's relative or absolute actions


class ARRobotData(ShardDataModule):
    """K-step robot histories for the AR transformer (label-free; see the module docstring).

    Args:
        steps: K, the history length (must equal the AR layout's ``steps``).
        window_every: a window starts every this many clips of an episode (1 = all windows).
        ldm: ``codes`` reads the LDM codes; ``none`` tokens only (the video-only transformer).
        require_dense: stop unless the frames were written with ``--clip-every 1`` (one AR step
            = one control step, as the closed loop steps the env).
        Other arguments: those of :class:`~videoworld.data.datamodule.ShardDataModule`.
    """

    make_target: ClassVar[str] = "make tokenizer ldm DOMAIN=robot"
    with_actions: ClassVar[bool] = False

    def __init__(
        self,
        data_dir: Path = Path("data/robot"),
        batch_size: int = 16,
        num_workers: int = 0,
        shuffle_buffer: int = 1000,
        resampled: bool = False,
        epoch_samples: int | None = None,
        train_split: str = "train",
        val_split: str = "val",
        seed: int = 0,
        steps: int = 4,
        window_every: int = 1,
        ldm: str = "codes",
        require_dense: bool = True,
    ) -> None:
        if ldm not in ("codes", "none"):
            raise ValueError(f"data ldm={ldm!r} is not known: use 'codes' or 'none'")
        self.sources = {"tokens": ("tokens.npy",)}
        if ldm == "codes":
            self.sources["codes"] = ("codes.npy",)
        if self.with_actions:
            self.sources["frames"] = ("meta.json",)
        super().__init__(
            data_dir=data_dir,
            batch_size=batch_size,
            num_workers=num_workers,
            shuffle_buffer=shuffle_buffer,
            resampled=resampled,
            epoch_samples=epoch_samples,
            train_split=train_split,
            val_split=val_split,
            predict_split=val_split,
            seed=seed,
        )
        self.steps, self.window_every, self.ldm, self.require_dense = (
            steps,
            window_every,
            ldm,
            require_dense,
        )
        self._instructions: dict[str, dict[int, str]] = {}

    def _check_dense(self, split: str) -> None:
        frames = self.data_dir / "frames" / split / "manifest.json"
        if not self.require_dense or not frames.is_file():
            return
        every = json.loads(frames.read_text()).get("params", {}).get("clip_every", 1)
        if every != 1:
            raise ValueError(
                f"{frames.parent} has clips every {every} control steps; the robot AR steps once per "
                f"control step: regenerate with 'python -m data_recipes.robot_demos --clip-every 1' "
                f"(or set data.init_args.require_dense: false to train on a coarser history)"
            )

    def instructions(self, split: str) -> dict[int, str]:
        if split not in self._instructions:
            self._instructions[split] = read_instructions(self.data_dir / "episodes" / split)
        return self._instructions[split]

    def shard_counts(self, split: str, train: bool) -> list[int]:
        root = self.split_dir("tokens", split)
        return [
            sum(
                windows_in(n, self.steps, self.window_every)
                for n in _shard_episode_counts(root / name)
            )
            for name in self.shard_names(split)
        ]

    def dataset(self, split: str, train: bool) -> wds.DataPipeline:
        if self.hparams.resampled:
            raise ValueError(
                "ARRobotData builds windows from whole shards: resampled: true is not supported"
            )
        self._check_dense(split)
        names = self.shard_names(split)
        roots = {s: self.split_dir(s, split) for s in self.sources}
        stages: list = [wds.SimpleShardList(names), wds.split_by_node, wds.split_by_worker]
        if train:
            stages.append(wds.detshuffle(bufsize=len(names), seed=self.hparams.seed))
        stages.append(partial(_zip_sources, roots=roots, members=self.sources))
        stages.append(partial(_windows, steps=self.steps, every=self.window_every))
        if train and self.hparams.shuffle_buffer > 1:
            stages.append(
                wds.shuffle(self.hparams.shuffle_buffer, rng=random.Random(self.hparams.seed))
            )
        stages.append(
            wds.map(
                partial(self._decode_window, instructions=self.instructions(split), split=split)
            )
        )
        return wds.DataPipeline(*stages)

    def _decode_window(
        self, window: dict, instructions: dict[int, str], split: str
    ) -> dict[str, Any]:
        members = wanted_all(self.sources)
        parts = [_decode_members(p, members) for p in window["parts"]]
        tokens = np.stack([p["tokens.npy"][0] for p in parts]).astype(np.int64)
        out: dict[str, Any] = {"tokens": torch.from_numpy(tokens)}
        if self.ldm == "codes":
            out["codes"] = torch.from_numpy(
                np.stack([p["codes.npy"] for p in parts]).astype(np.int64)
            )
        if self.with_actions:
            c = self.chunk
            # the expert's own actions (the executed ones differ where the recipe's perturb
            # pushed the arm; data from before that option has the executed ones only)
            acts = [
                np.asarray(
                    p["meta.json"].get("expert_actions", p["meta.json"]["actions"])[:c], np.float32
                )
                for p in parts
            ]
            if any(len(a) < c for a in acts):
                raise ValueError(
                    f"chunk {c} needs {c} actions per clip; the clips of {window['__key__']} hold "
                    f"{min(len(a) for a in acts)} (their H): use chunk <= H"
                )
            if self.action_space == "target":  # xyz: the targets after each action
                from videoworld.envs.tabletop import target_to_unit

                ep_targets = self.targets(split)[episode_of(window["__key__"])]
                for a, p in zip(acts, parts):
                    t = step_of(p["__key__"])
                    a[:, :3] = target_to_unit(ep_targets[t + 1 : t + 1 + c])
            out["actions"] = torch.from_numpy(np.stack(acts) if c > 1 else np.stack(acts)[:, 0])
            out["action_space"] = self.action_space
            if self.proprio:
                out["robot_obs"] = torch.from_numpy(
                    np.stack(
                        [np.asarray(p["meta.json"]["robot_obs"][0], np.float32) for p in parts]
                    )
                )
        key = window["__key__"]
        ep = episode_of(key)
        if ep not in instructions:
            raise KeyError(
                f"episode {ep} of clip {key} has no episodes/ meta.json: re-run the robot recipe"
            )
        out["instruction"] = instructions[ep]
        for k in ("__key__", "__shard__", "__index__"):
            out[k] = window[k]
        return out


class OracleRobotData(ARRobotData):
    """:class:`ARRobotData` plus each step's action: the expert's own (``meta.json``
    ``expert_actions``, or ``actions`` in data made before the recipe recorded both; they differ
    only where the recipe's ``perturb`` pushed the arm). The data of the action-supervised
    oracle baseline (Table 2), which may read labels on every episode."""

    label_free: ClassVar[bool] = False
    with_actions: ClassVar[bool] = True

    def __init__(
        self,
        chunk: int = 1,
        proprio: bool = False,
        action_space: str = "relative",
        **kwargs: Any,
    ) -> None:
        """``chunk``: actions per step, ``[K, chunk, 7]`` (``chunk`` > 1, for the oracle's action
        chunking; the clips' next H actions bound it), else ``[K, 7]``. ``proprio``: also
        ``robot_obs`` float32 [K, 15], the robot state at each step's frame. ``action_space``:
        ``relative`` (CALVIN's ``rel_actions``) or ``target``: xyz is the controller's TCP target
        after the action (CALVIN's absolute ``actions``), in 5 cm units from the start pose
        (:func:`~videoworld.envs.tabletop.target_to_unit`); Euler and gripper stay relative."""
        super().__init__(ldm="none", **kwargs)  # tokens and actions; the oracle reads no codes
        if chunk < 1:
            raise ValueError(f"chunk must be >= 1, got {chunk}")
        if action_space not in ACTION_SPACES:
            raise ValueError(f"action_space {action_space!r} is not known: use {ACTION_SPACES}")
        self.chunk, self.proprio, self.action_space = chunk, proprio, action_space
        self._targets: dict[str, dict[int, np.ndarray]] = {}

    def targets(self, split: str) -> dict[int, np.ndarray]:
        if split not in self._targets:
            self._targets[split] = read_targets(self.data_dir / "episodes" / split)
        return self._targets[split]
