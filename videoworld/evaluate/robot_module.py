"""The robot evaluation stage as a LightningModule (paper Sec. 4.3 and 5.3, Table 2).

``videoworld test --config configs/robot/eval.yaml`` (``make eval DOMAIN=robot``, ``videoworld eval
robot``) streams rollout jobs from :class:`~videoworld.evaluate.robot_data.RobotEvalData`; each
batch of jobs is rolled out by every agent (scripted expert, action-supervised oracle, video-only
transformer, VideoWorld, random actions; :mod:`videoworld.evaluate.robot_agent`) in parallel
environments of the tabletop (``videoworld/Tabletop-v0``'s
:class:`~videoworld.envs.tabletop.TabletopEnv`), at most ``max_steps`` steps (CALVIN: 360), a
rollout ending at the task's success. At the end: success per
task, per group (Push, Open/Close, Turn on/off) and per instruction phrasing split, TensorBoard
scalars, ``eval.json`` and rollout MP4s (``mp4v``) in the run folder, and the report
(:mod:`videoworld.evaluate.robot_report`).
"""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
import torch

from videoworld.ar.load import load_ar, make_target, require_ckpt
from videoworld.evaluate.robot_agent import (
    ExpertAgent,
    OracleAgent,
    RandomAgent,
    VideoWorldAgent,
)

AGENTS = ("expert", "oracle", "video-only", "videoworld", "random")


def summarise(rollouts: list[dict]) -> dict[str, Any]:
    """Rollout records -> success rates per agent: ``tasks``, ``groups``, ``splits`` (instruction
    phrasings) and ``groups_by_split``, each ``{name: {"success": rate, "n": count}}``."""

    def rate(rs: list[dict]) -> dict:
        return {
            "success": float(np.mean([r["success"] for r in rs])) if rs else float("nan"),
            "n": len(rs),
        }

    out: dict[str, Any] = {}
    by_agent: dict[str, list[dict]] = defaultdict(list)
    for r in rollouts:
        by_agent[r["agent"]].append(r)
    for agent, rs in by_agent.items():
        res: dict[str, Any] = {"all": rate(rs)}
        for field, name in (
            ("task", "tasks"),
            ("group", "groups"),
            ("instruction_split", "splits"),
        ):
            keys = sorted({r[field] for r in rs})
            res[name] = {k: rate([r for r in rs if r[field] == k]) for k in keys}
        res["groups_by_split"] = {
            s: {
                g: rate([r for r in rs if r["group"] == g and r["instruction_split"] == s])
                for g in sorted({r["group"] for r in rs})
            }
            for s in sorted({r["instruction_split"] for r in rs})
        }
        out[agent] = res
    return out


class RobotEvalModule(L.LightningModule):
    """Closed-loop evaluation of VideoWorld and its baselines on the 12 tabletop tasks.

    Args:
        agents: which agents to roll out (names in :data:`AGENTS`).
        ar_ckpt: VideoWorld's AR (its tokenizer comes from its own hparams).
        video_only_ckpt: the video-only transformer (``ldm: none``).
        oracle_ckpt: the action-supervised oracle (:mod:`videoworld.ar.oracle`).
        idm_ckpt: the robot IDM (VideoWorld and video-only).
        ldm_ckpt: the LDM (codes of the video-only agent's predicted transitions).
        tokenizer_ckpt: the frozen tokenizer (frames <-> tokens) of the learned agents (default:
            the AR's own).
        max_steps: rollout limit (CALVIN: 360).
        image_size: camera side when no learned agent fixes it (else the tokenizer's).
        videos_per_group: rollouts per agent and task group saved as MP4.
        temperature, top_k: AR sampling (0: greedy).
        report: the markdown report (PNG chart beside it).
    """

    def __init__(
        self,
        agents: list[str] = list(AGENTS),  # noqa: B006
        ar_ckpt: Path | None = Path("runs/robot/ar/checkpoints/best.ckpt"),
        video_only_ckpt: Path | None = Path("runs/robot/ar_video_only/checkpoints/best.ckpt"),
        oracle_ckpt: Path | None = Path("runs/robot/ar_oracle/checkpoints/best.ckpt"),
        idm_ckpt: Path | None = Path("runs/robot/idm/checkpoints/best.ckpt"),
        ldm_ckpt: Path | None = Path("runs/robot/ldm/checkpoints/best.ckpt"),
        tokenizer_ckpt: Path | None = None,
        max_steps: int = 360,
        image_size: int = 64,
        videos_per_group: int = 1,
        temperature: float = 0.0,
        top_k: int = 0,
        report: Path = Path("runs/robot/report.md"),
        seed: int = 0,
    ) -> None:
        super().__init__()
        self.save_hyperparameters()
        bad = [a for a in agents if a not in AGENTS]
        if bad:
            raise ValueError(f"unknown agents {bad}: choose from {AGENTS}")
        self.agents: dict[str, Any] = {}
        self.rollouts: list[dict] = []
        self.envs: list = []  # the last rollout's envs, closed when the next one starts
        self._videos: dict[tuple[str, str], int] = defaultdict(int)

    # ------------------------------------------------------------------ setup
    def setup(self, stage: str) -> None:
        from videoworld.ar.oracle import OracleModule
        from videoworld.ar.tokenizer import load_frozen_tokenizer
        from videoworld.idm.module import load_idm
        from videoworld.ldm.module import LDMModule

        hp, names = self.hparams, list(self.hparams.agents)

        idm = (
            load_idm(require_ckpt(hp.idm_ckpt, make_target("idm", "robot"), "IDM"))
            if {"videoworld", "video-only"} & set(names)
            else None
        )
        tokenizer = None
        if hp.tokenizer_ckpt is not None and set(names) - {"expert"}:
            tokenizer = load_frozen_tokenizer(
                require_ckpt(hp.tokenizer_ckpt, make_target("tokenizer", "robot"), "tokenizer")
            )
        if "videoworld" in names:
            ar = load_ar(hp.ar_ckpt, "ar", "robot")
            self.agents["videoworld"] = VideoWorldAgent(
                ar, idm, None, "videoworld", hp.temperature, hp.top_k, hp.seed, tokenizer
            )
            tokenizer = tokenizer or ar.tokenizer
        if "video-only" in names:
            ldm = LDMModule.load_from_checkpoint(
                require_ckpt(hp.ldm_ckpt, make_target("ldm", "robot"), "LDM"), map_location="cpu"
            ).eval()
            vo = load_ar(hp.video_only_ckpt, "ar_video_only", "robot")
            self.agents["video-only"] = VideoWorldAgent(
                vo, idm, ldm, "video-only", hp.temperature, hp.top_k, hp.seed, tokenizer
            )
        if "oracle" in names:
            if tokenizer is None:
                raise ValueError("the oracle needs a tokenizer: set model.init_args.tokenizer_ckpt")
            oracle = OracleModule.load_from_checkpoint(
                require_ckpt(hp.oracle_ckpt, make_target("ar_oracle", "robot"), "oracle"),
                map_location="cpu",
            )
            self.agents["oracle"] = OracleAgent(oracle, tokenizer)
        if "expert" in names:
            self.agents["expert"] = ExpertAgent()
        if "random" in names:
            self.agents["random"] = RandomAgent()
        self.image_size = (
            int(tokenizer.hparams.image_size) if tokenizer is not None else hp.image_size
        )

    def on_test_start(self) -> None:
        """Put the learned agents' models on the trainer's device (a GPU in the paper tier). They
        move their inputs there themselves, and the agents bring their outputs back to the CPU,
        where the simulator runs."""
        for agent in self.agents.values():
            for name in ("ar", "idm", "ldm", "oracle", "tokenizer"):
                model = getattr(agent, name, None)
                if model is not None:
                    model.to(self.device)

    def _new_envs(self, blind: list[bool]) -> list:
        """A new simulation for each job of a rollout batch; ``blind`` ones render no camera: for
        agents that read no frames (expert, random), in rollouts that are not filmed. Rendering
        does not touch the physics, so their rollouts are the same, at a third of the cost of a
        step.

        A new simulation each time, not a pooled one reset with ``restoreState``: that does not
        undo everything an earlier episode left in the simulation (bullet3 issues #2982, #4387; the
        data recipe's :func:`~data_recipes.robot_demos.fresh_env`). With pooled envs, an oracle
        rollout that fails on a new env succeeded after the env had run the Push and Open/Close
        rollouts, so an agent's figures depended on which agents and batches ran before it
        (docs/BENCHMARKS.md, "Robot main job", session 34). Building an env takes about 50 ms,
        against seconds for a rollout. The last rollout's envs stay open until the next
        rollout, so a caller can read their final state."""
        from videoworld.envs.tabletop import TabletopEnv

        self._close_envs()
        self.envs = [
            TabletopEnv(
                image_size=self.image_size,
                max_episode_steps=self.hparams.max_steps,
                cameras=() if b else ("static",),
            )
            for b in blind
        ]
        return self.envs

    def _close_envs(self) -> None:
        for env in self.envs:
            env.close()
        self.envs = []

    # ------------------------------------------------------------------ rollouts
    def test_step(self, batch: list[dict], batch_idx: int) -> None:
        for name in self.hparams.agents:
            self.rollouts.extend(self.rollout(name, batch))

    @torch.no_grad()
    def rollout(self, name: str, jobs: list[dict]) -> list[dict]:
        """Roll ``jobs`` out with agent ``name`` in parallel envs -> one record per job."""
        agent = self.agents[name]
        record = [self._wants_video(name, j) for j in jobs]
        blind = not getattr(agent, "reads_frames", True)
        envs = self._new_envs([blind and not r for r in record])
        size = self.image_size
        blank = np.zeros((size, size, 3), np.uint8)  # a blind env's frame: the agent ignores it
        obs, instructions = [], []
        for env, job in zip(envs, jobs):
            env.instruction_split = job["instruction_split"]
            o, info = env.reset(seed=job["seed"], options={"task": job["task"]})
            obs.append(o.get("rgb_static", blank))
            instructions.append(info["instruction"])
        agent.reset(np.stack(obs), instructions, envs, [j["seed"] for j in jobs])
        film = [[o] if r else None for o, r in zip(obs, record)]
        preds = [[] if r else None for r in record]
        active, success, steps = list(range(len(jobs))), [False] * len(jobs), [0] * len(jobs)
        while active:
            actions = agent.act(np.stack([obs[i] for i in active]), active)
            pred = getattr(agent, "last_pred", None)
            still = []
            for row, (i, action) in enumerate(zip(active, actions)):
                o, _, terminated, truncated, info = envs[i].step(np.asarray(action, np.float32))
                obs[i], steps[i] = o.get("rgb_static", blank), steps[i] + 1
                if film[i] is not None:
                    film[i].append(obs[i])
                    if pred is not None:
                        preds[i].append(
                            (pred[row].permute(1, 2, 0).numpy() * 255).round().astype(np.uint8)
                        )
                if terminated or truncated or steps[i] >= self.hparams.max_steps:
                    success[i] = bool(info["success"])
                else:
                    still.append(i)
            active = still
        out = []
        for i, job in enumerate(jobs):
            rec = {
                "agent": name,
                **job,
                "instruction": instructions[i],
                "success": success[i],
                "steps": steps[i],
            }
            out.append(rec)
            if film[i] is not None:
                self._save_video(rec, film[i], preds[i])
        return out

    def _wants_video(self, name: str, job: dict) -> bool:
        key = (name, job["group"])
        if self._videos[key] >= self.hparams.videos_per_group:
            return False
        self._videos[key] += 1
        return True

    def _save_video(self, rec: dict, frames: list[np.ndarray], preds: list[np.ndarray]) -> None:
        from data_recipes.robot_media import write_mp4

        if preds:  # observation | generated next frame (the last observation has no prediction)
            preds = [*preds, np.zeros_like(preds[-1])]
            frames = [np.concatenate([f, p], axis=1) for f, p in zip(frames, preds)]
        frames = [np.repeat(np.repeat(f, 2, 0), 2, 1) for f in frames]
        path = (
            self.run_dir
            / "videos"
            / f"{rec['agent']}_{rec['group']}_{rec['task']}_s{rec['seed']}.mp4"
        )
        path.parent.mkdir(parents=True, exist_ok=True)
        write_mp4(path, frames)

    @property
    def run_dir(self) -> Path:
        return Path(self.trainer.log_dir or ".") if self._trainer is not None else Path(".")

    # ------------------------------------------------------------------ results
    def on_test_epoch_end(self) -> None:
        results = {
            "summary": summarise(self.rollouts),
            "rollouts": self.rollouts,
            "max_steps": self.hparams.max_steps,
        }
        for agent, res in results["summary"].items():
            self.log(f"test/{agent}/all", res["all"]["success"])
            for kind in ("groups", "splits"):
                for key, val in res[kind].items():
                    self.log(f"test/{agent}/{key}", val["success"])
        self.run_dir.mkdir(parents=True, exist_ok=True)
        (self.run_dir / "eval.json").write_text(json.dumps(results, indent=1))
        from videoworld.evaluate.robot_report import write_robot_report

        write_robot_report(
            results["summary"],
            Path(self.hparams.report),
            videos=self.run_dir / "videos",
            max_steps=self.hparams.max_steps,
            rollouts=self.rollouts,
        )
        self._close_envs()

    def configure_optimizers(self):
        return None
