"""Closed-loop robot agents of the evaluation (paper Sec. 4.3 and supplement A, "Robotics action
execution"): VideoWorld, the video-only transformer, the action-supervised oracle, the
scripted expert and random actions (the chance level), all behind one batched interface.

Each agent controls a batch of environments stepped in lockstep: ``reset(obs, instructions,
envs)`` at the start of the episodes, then ``act(obs) -> actions [B, 7]`` every step (``obs``: the
static-camera frames uint8 [B, S, S, 3] of the environments still running, ``active`` their
indices). VideoWorld: the new observation x_t joins a history of at most K-1 steps (frame tokens
of the frozen tokenizer, codes the AR generated at earlier steps); the AR generates this step's
H codes and the next frame x̂_{t+1} (decoded by the tokenizer); the IDM maps (x̂_{t+1}, codes,
x_t) to the action, which the env executes (supplement A). An IDM or oracle trained with
``proprio`` also gets the robot's state (``robot_obs``) at x_t, read from the env. The video-only
transformer has no codes: its IDM gets the LDM's codes of its own predicted transition (x_t,
x̂_{t+1} held for the H frames), the frozen LDM used as a fixed perception of change. An IDM
trained with ``chunk`` > 1 predicts the next ``chunk`` actions, and the agent executes their
temporal ensemble, as the oracle's. The oracle reads the action off its head directly; the expert
plans from the simulator state.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from einops import rearrange, repeat


def to_chw(frames: np.ndarray) -> torch.Tensor:
    """uint8 [B, S, S, 3] -> uint8 [B, 3, S, S]."""
    return rearrange(torch.from_numpy(np.ascontiguousarray(frames)), "b y x c -> b c y x")


def append_step(
    history: torch.Tensor | None, now: torch.Tensor, active: Sequence[int], envs: int, keep: int
) -> torch.Tensor:
    """One step of a per-env history ``[envs, k, ...]``: the active envs' rows get ``now``
    ``[len(active), ...]``, the finished ones repeat their last entry (zeros at the first step);
    at most the last ``keep`` steps are kept."""
    full = now.new_zeros((envs, *now.shape[1:])) if history is None else history[:, -1].clone()
    full[list(active)] = now
    out = full[:, None] if history is None else torch.cat([history, full[:, None]], 1)
    return out[:, -keep:]


class ExpertAgent:
    """The scripted expert of the data recipe (``videoworld.envs.expert.ScriptedExpert``): the
    "upper bound" row of the table; it plans from the simulator state, not from pixels."""

    name = "expert"
    reads_frames = False  # the eval may step it in envs that render nothing

    def reset(
        self, obs: np.ndarray, instructions: Sequence[str], envs: Sequence, seeds: Sequence[int]
    ) -> None:
        from videoworld.envs.expert import ScriptedExpert

        self.experts = [ScriptedExpert(env, seed) for env, seed in zip(envs, seeds)]
        for e in self.experts:
            e.reset()

    def act(self, obs: np.ndarray, active: Sequence[int]) -> np.ndarray:
        return np.stack([self.experts[i].act() for i in active])


class RandomAgent:
    """Uniform random actions from the env's action space, one seeded generator per rollout: the
    chance level of the table (a flailing arm can push a switch or a block by accident)."""

    name = "random"
    reads_frames = False

    def reset(
        self, obs: np.ndarray, instructions: Sequence[str], envs: Sequence, seeds: Sequence[int]
    ) -> None:
        self.space = envs[0].action_space
        self.rngs = [np.random.default_rng(int(seed)) for seed in seeds]

    def act(self, obs: np.ndarray, active: Sequence[int]) -> np.ndarray:
        low, high = self.space.low, self.space.high
        return np.stack([self.rngs[i].uniform(low, high) for i in active]).astype(np.float32)


class HistoryAgent:
    """Shared part of the learned agents: frame tokens of the last ``steps`` observations."""

    def __init__(self, tokenizer, steps: int) -> None:
        self.tokenizer, self.steps = tokenizer, steps

    def reset(
        self, obs: np.ndarray, instructions: Sequence[str], envs: Sequence, seeds: Sequence[int]
    ) -> None:
        self.instructions = list(instructions)
        self.tokens: torch.Tensor | None = None  # [B, k, h, w] of all envs
        self.codes: torch.Tensor | None = None  # [B, k-1, H] generated codes of earlier steps
        self.envs = list(envs)
        self.states: torch.Tensor | None = None  # robot_obs history [B, k, 15] (proprio)

    def observe(self, obs: np.ndarray, active: Sequence[int]) -> tuple[torch.Tensor, torch.Tensor]:
        """Encode the active envs' frames, append them to the history (finished envs repeat their
        last frame) -> (history tokens of the active envs [b, k, h, w], frames [b, 3, S, S])."""
        frames = to_chw(obs)
        ids = self.tokenizer.encode(frames).cpu()
        self.tokens = append_step(self.tokens, ids, active, len(self.instructions), self.steps)
        return self.tokens[list(active)], frames

    def instr(self, active: Sequence[int]) -> list[str]:
        return [self.instructions[i] for i in active]

    def observe_state(self, active: Sequence[int]) -> torch.Tensor:
        """The robots' ``robot_obs`` now (the state of the frame just observed: nothing moves
        between the env's step and this call) joins a history aligned with the tokens' -> [b, k,
        15] of the active envs. Only for models that read proprioception (``proprio``)."""
        now = torch.from_numpy(
            np.stack([self.envs[i].unwrapped.scene.robot.observation() for i in active])
        )
        self.states = append_step(self.states, now, active, len(self.instructions), self.steps)
        return self.states[list(active)]


class VideoWorldAgent(HistoryAgent):
    """AR (codes + next frame) -> IDM -> action; with ``ldm`` and an AR trained with ``ldm: none``
    it is the video-only transformer (codes for the IDM from the LDM, see the module docstring).

    Args:
        ar: the robot :class:`~videoworld.ar.module.ARModule`.
        idm: the robot IDM (``predict_chunk``: one action, or ``chunk`` of them).
        ldm: the frozen LDM, needed only for an AR without codes.
        temperature, top_k: sampling of the AR (0: greedy).
        tokenizer: the frozen tokenizer (default: the AR's own ``tokenizer_ckpt``).
    """

    def __init__(
        self,
        ar,
        idm,
        ldm=None,
        name: str = "videoworld",
        temperature: float = 0.0,
        top_k: int = 0,
        seed: int = 0,
        tokenizer=None,
    ) -> None:
        tokenizer = tokenizer if tokenizer is not None else ar.tokenizer
        if tokenizer is None:
            raise ValueError(
                f"agent {name!r}: no tokenizer to encode/decode frames: set the eval's tokenizer_ckpt"
            )
        if ar.cfg.steps < 2:
            raise ValueError(
                f"agent {name!r}: the AR's layout.steps is {ar.cfg.steps}; the closed loop needs "
                f"K >= 2 (K-1 observed steps + the generated next image fit one training sequence)"
            )
        # K-1 observed steps: the step's codes and the generated next image then complete a
        # K-step training sequence (a K-step history would run past the positions it learnt)
        super().__init__(tokenizer, ar.cfg.steps - 1)
        self.ar, self.idm, self.ldm, self.name = ar.eval(), idm.eval(), ldm, name
        self.with_codes = ar.layout.with_codes
        if not self.with_codes and ldm is None:
            raise ValueError(
                f"agent {name!r}: the AR has no codes, so the IDM needs the LDM: set ldm_ckpt"
            )
        self.temperature, self.top_k = temperature, top_k
        self.generator = torch.Generator().manual_seed(seed)
        self.last_pred: torch.Tensor | None = None  # generated next frames [b, 3, S, S] (videos)
        self.chunk = int(idm.hparams.get("chunk", 1))
        self.decay = float(idm.hparams.get("ensemble_decay", 0.0))

    def reset(self, obs, instructions, envs, seeds) -> None:
        super().reset(obs, instructions, envs, seeds)
        self.H = self.ar.cfg.H if self.with_codes else self.ldm.H
        self.past: list[list[torch.Tensor]] = [[] for _ in instructions]  # IDM chunks, newest last

    @torch.no_grad()
    def act(self, obs: np.ndarray, active: Sequence[int]) -> np.ndarray:
        hist, frames = self.observe(obs, active)
        k = hist.shape[1]
        past = None
        if self.with_codes and k > 1:
            past = self.codes[list(active)][:, -(k - 1) :]
        out = self.ar.generate_step(
            hist,
            past,
            self.instr(active),
            self.temperature,
            self.top_k,
            self.generator if self.temperature > 0 else None,
        )
        h, w = self.ar.cfg.grid
        nxt = (
            self.tokenizer.decode(rearrange(out["next_tokens"], "b (h w) -> b h w", h=h, w=w))
            .float()
            .clamp(0, 1)
        )
        self.last_pred = nxt.cpu()
        if self.with_codes:
            codes = out["codes"].cpu()
        else:
            pred_u8 = (nxt * 255).round().byte().cpu()
            clip = torch.cat(
                [frames[:, None], repeat(pred_u8, "b c y x -> b t c y x", t=self.H)], 1
            )
            codes = self.ldm.codes(clip).cpu()
        self.codes = append_step(self.codes, codes, active, len(self.instructions), self.steps)
        state = self.observe_state(active)[:, -1] if self.idm.hparams.get("proprio") else None
        device = self.idm.device
        chunks = self.idm.predict_chunk(
            nxt.to(device), codes.to(device), frames.to(device), state
        ).cpu()  # [b, chunk, 7]
        if self.chunk == 1:
            return chunks[:, 0].numpy()
        from videoworld.ar.oracle import to_action

        out = []
        for row, i in enumerate(active):
            self.past[i] = (self.past[i] + [chunks[row]])[-self.chunk :]
            out.append(temporal_ensemble(self.past[i], self.decay))
        return to_action(torch.stack(out)).numpy()


class OracleAgent(HistoryAgent):
    """The action-supervised transformer (:class:`~videoworld.ar.oracle.OracleModule`): history
    of frame tokens + instruction -> action, no generated frames, no IDM. An oracle trained with
    ``chunk`` > 1 predicts the next ``chunk`` actions every step; the action executed is the
    weighted mean of the predictions made for this step by the last ``chunk`` calls (ACT's
    temporal ensemble, the oldest weighted most for ``ensemble_decay`` > 0). An oracle trained
    with ``proprio`` also reads each env's ``robot_obs`` (the robot's own state, as CALVIN's
    policies do, and as an IDM with ``proprio`` does for VideoWorld and video-only). An oracle
    with ``action_space: target`` predicts TCP targets, and the agent steps towards them."""

    def __init__(self, oracle, tokenizer, name: str = "oracle") -> None:
        super().__init__(tokenizer, oracle.cfg.steps)
        self.oracle, self.name = oracle.eval(), name
        self.chunk = getattr(oracle, "chunk", 1)
        self.decay = float(oracle.hparams.get("ensemble_decay", 0.0))

    def reset(self, obs, instructions, envs, seeds) -> None:
        super().reset(obs, instructions, envs, seeds)
        self.past: list[list[torch.Tensor]] = [[] for _ in instructions]  # newest last

    @torch.no_grad()
    def act(self, obs: np.ndarray, active: Sequence[int]) -> np.ndarray:
        from videoworld.ar.oracle import to_action

        hist, _ = self.observe(obs, active)
        state = self.observe_state(active) if self.oracle.proprio is not None else None
        chunks = self.oracle.predict_chunk(hist, self.instr(active), state).cpu()  # [b, chunk, 7]
        out = []
        for row, i in enumerate(active):
            self.past[i] = (self.past[i] + [chunks[row]])[-self.chunk :]
            out.append(temporal_ensemble(self.past[i], self.decay))
        raw = torch.stack(out)
        actions = to_action(raw).numpy()
        if self.oracle.hparams.get("action_space", "relative") == "target":
            actions[:, :3] = self.towards([self.envs[i] for i in active], raw[:, :3].numpy())
        return actions

    @staticmethod
    def towards(envs: Sequence, unit_targets: np.ndarray) -> np.ndarray:
        """Predicted TCP targets [b, 3] (units of :func:`~videoworld.envs.tabletop.target_to_unit`)
        -> CALVIN relative xyz [b, 3]: the step from each env's current target towards them, at
        most 2 cm (the subtraction CALVIN's absolute-action controller does, with the relative
        step's cap)."""
        from videoworld.envs.tabletop import MAX_POS_STEP, unit_to_target

        now = np.stack([env.unwrapped.target_pos for env in envs])
        return np.clip((unit_to_target(unit_targets) - now) / MAX_POS_STEP, -1, 1)


def temporal_ensemble(chunks: Sequence[torch.Tensor], decay: float) -> torch.Tensor:
    """ACT's temporal ensemble. ``chunks``: the chunks [chunk, 7] predicted at the last ``n``
    steps, oldest first (``n`` <= chunk); the j-th oldest was made ``n-1-j`` steps ago, so its
    row ``n-1-j`` is its action for now. Returns their mean weighted by ``exp(-decay * j)``."""
    n = len(chunks)
    preds = torch.stack([c[n - 1 - j] for j, c in enumerate(chunks)])
    w = torch.exp(-decay * torch.arange(n, dtype=torch.float32))
    return (w[:, None] * preds).sum(0) / w.sum()
