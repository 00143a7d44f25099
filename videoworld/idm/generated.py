"""Closed-loop inputs for the IDM (issues 7 and 10, supplement A): the AR model's own next frame
and codes.

In play the IDM never sees a true next frame: it gets the frame and the codes the AR transformer
generated. :class:`GeneratedInputs` (Go, from the tokens of x_t) and
:class:`RobotGeneratedInputs` (robot, from the history the closed loop holds at x_t) produce
exactly those for training and validation samples (the frozen AR, greedy), so the IDM can be
fine-tuned on them (``generated_fraction`` of each training batch) and scored on them. The AR
is frozen and greedy, so each sample's inputs are generated once and kept by sample key.
Nothing here reads a label: the labels stay the IDM's own labelled subset.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import torch
from einops import rearrange
from torch import Tensor
from webdataset.tariterators import tarfile_samples

from videoworld.ar.load import load_ar

# the way out when the AR is missing: the IDM can fit without generated inputs
NO_AR = "or set model.init_args.ar_ckpt null to train on true next frames only"


def generated_inputs(hparams: Any, data_dir: str | Path | None):
    """The IDM's source of generated inputs from its ``hparams`` (``domain``, ``ar_ckpt``,
    ``tokenizer_ckpt``); the robot's needs ``data_dir``, the data module's root, whose exports
    hold the histories the AR continues."""
    if hparams.domain == "go":
        return GeneratedInputs(hparams.ar_ckpt, tokenizer_ckpt=hparams.tokenizer_ckpt)
    if data_dir is None:
        raise ValueError(
            "the robot IDM's ar_ckpt needs a Trainer with the IDM data module (its data_dir "
            "holds the exports the AR's histories come from)"
        )
    return RobotGeneratedInputs(hparams.ar_ckpt, data_dir, hparams.tokenizer_ckpt)


def check_input_options(
    domain: str,
    proprio: bool,
    generated_target: str,
    generated_fraction: float,
    still_fraction: float,
    swap_codes_fraction: float = 0.0,
) -> None:
    """The IDM's input options against each other and the domain (a ValueError naming the fix)."""
    if proprio and domain != "robot":
        raise ValueError("proprio (the robot state as an input) is for the robot IDM")
    if generated_target not in ("label", "consistent"):
        raise ValueError(
            f"generated_target must be 'label' or 'consistent', got {generated_target!r}"
        )
    if generated_target == "consistent" and domain != "go":
        raise ValueError(
            "generated_target 'consistent' compares the AR's move code with the clip's: it is "
            "for the Go IDM; use 'label' for the robot"
        )
    for name, frac in (
        ("generated_fraction", generated_fraction),
        ("still_fraction", still_fraction),
        ("swap_codes_fraction", swap_codes_fraction),
    ):
        if not 0.0 <= frac <= 1.0:
            raise ValueError(f"{name}={frac} must be in [0, 1]")
    if still_fraction and domain != "go":
        raise ValueError(
            "still_fraction labels unchanged frames a pass: it is for the Go IDM (robot: 0)"
        )
    if swap_codes_fraction and domain != "go":
        raise ValueError(
            "swap_codes_fraction keeps the frame's move under another clip's codes: it is for "
            "the Go IDM (robot: 0)"
        )
    if still_fraction + swap_codes_fraction > 1.0:
        raise ValueError(
            f"still_fraction={still_fraction} + swap_codes_fraction={swap_codes_fraction} "
            "exceed 1: they take separate rows of a batch; lower one"
        )


def consistent_rows(generated: GeneratedInputs, batch: dict[str, Any], k: int) -> Tensor:
    """Rows of a Go IDM batch to keep [B] with ``generated_target: consistent``: the true rows,
    and the first ``k`` (generated) rows where the AR's move code z^1 is the true clip's (the
    LDM's z^1 names the move), so that their frame shows the move they are labelled with. A
    generated row's target is the clip's true move though the AR may have drawn another; with
    ``label`` every row counts, and from those the IDM learns to guess the move from x_t: a
    policy of its own, from the labels, where it should read the AR's."""
    _, g_codes = generated(batch["__key__"][:k], batch["frames"][:k, 0])
    keep = torch.ones(batch["codes"].shape[0], dtype=torch.bool, device=batch["codes"].device)
    keep[:k] = g_codes[:, 0].to(keep.device) == batch["codes"][:k, 0]
    return keep


def still_rows(batch: dict[str, Any], n: int, pass_class: int) -> dict[str, Any]:
    """A Go IDM batch whose last ``n`` rows show no change (x_{t+1} := x_t) and are labelled a
    pass, their codes kept: a frame without the move its codes name reads as no move. The AR
    draws such frames (no new stone, codes of a move); the true clips never show one."""
    if n <= 0:
        return batch
    frames, move = batch["frames"].clone(), batch["move"].clone()
    frames[-n:, 1] = frames[-n:, 0]
    move[-n:] = pass_class
    return {**batch, "frames": frames, "move": move}


def swapped_code_rows(batch: dict[str, Any], start: int, n: int) -> dict[str, Any]:
    """A Go IDM batch whose rows ``start .. start+n-1`` carry the codes of the row before (the
    first takes the last one's: rolled by one), their frames and moves kept: where the codes name another move than the
    frame shows, the frame's move is the label (the true clips never show that). Aimed at the
    AR's illegal first proposals beside a drawn legal stone; no effect measured (session 40,
    ``configs/idm.yaml``). ``n`` < 2: unchanged."""
    if n < 2:
        return batch
    codes = batch["codes"].clone()
    codes[start : start + n] = batch["codes"][start : start + n].roll(1, dims=0)
    return {**batch, "codes": codes}


def select_rows(batch: dict[str, Any], keep: Tensor) -> dict[str, Any]:
    """The rows of ``batch`` where ``keep`` [B] is true (tensors and per-sample lists alike)."""
    mask = keep.tolist()
    return {
        name: value[keep] if torch.is_tensor(value) else [v for v, m in zip(value, mask) if m]
        for name, value in batch.items()
    }


class GeneratedInputs:
    """The frozen VideoWorld AR model (with its tokenizer) as a source of IDM inputs.

    Args:
        ar_ckpt: checkpoint of a Go AR model that generates codes and the next frame
            (``predict: codes+video``) and knows its tokenizer (``tokenizer_ckpt``).
        batch_size: boards generated per call of the AR (bounds memory, not results).
        tokenizer_ckpt: the tokenizer that reads the boards and draws the next frame: the one
            the AR was fitted on (``None``: the path the AR checkpoint keeps).
    """

    def __init__(
        self, ar_ckpt: str | Path, batch_size: int = 64, tokenizer_ckpt: str | Path | None = None
    ) -> None:
        path = Path(ar_ckpt)
        self.ar = load_ar(path, tokenizer_ckpt=tokenizer_ckpt, hint=NO_AR)
        layout = self.ar.layout
        if self.ar.cfg.domain != "go" or not (layout.with_codes and layout.with_next):
            raise ValueError(
                f"ar_ckpt {path} must be a Go AR that generates codes and the next frame "
                f"(domain go, predict codes+video); it has domain {self.ar.cfg.domain!r}, "
                f"predict {self.ar.hparams.predict!r}"
            )
        if self.ar.tokenizer is None:
            raise ValueError(f"ar_ckpt {path} has no tokenizer_ckpt: it cannot read boards")
        self.batch_size = batch_size
        self._cache: dict[str, tuple[Tensor, Tensor]] = {}

    def __len__(self) -> int:
        return len(self._cache)

    @torch.no_grad()
    def __call__(self, keys: list[str], current: Tensor) -> tuple[Tensor, Tensor]:
        """Sample ``keys`` [B] and their current frames uint8 [B, 3, S, S] -> the AR's next frames
        uint8 [B, 3, S, S] and code ids [B, H], on ``current``'s device."""
        self._make(keys, current, self.batch_size)
        nxt = torch.stack([self._cache[k][0] for k in keys]).to(current.device)
        codes = torch.stack([self._cache[k][1] for k in keys]).to(current.device)
        return nxt, codes

    @torch.no_grad()
    def _make(self, keys: list[str], current: Tensor, batch_size: int) -> int:
        """Generate and keep the inputs of the ``keys`` not kept yet; returns how many."""
        todo = [i for i, k in enumerate(keys) if k not in self._cache]
        for start in range(0, len(todo), batch_size):
            rows = todo[start : start + batch_size]
            frames = current[rows].cpu()
            gen = self.ar.generate_move(self.ar.tokenizer.encode(frames))
            nxt = (gen["next_frame"].clamp(0, 1) * 255).round().to(torch.uint8).cpu()
            for j, i in enumerate(rows):
                self._cache[keys[i]] = (nxt[j], gen["codes"][j].cpu())
        return len(todo)

    def prefetch(self, samples: Iterable[dict], batch_size: int = 256) -> int:
        """Generate (and keep) the inputs of every sample (``__key__``, ``frames`` [T, 3, S, S]
        uint8 with x_t first) of ``samples`` in batches of ``batch_size``; returns how many."""
        keys: list[str] = []
        frames: list[Tensor] = []
        n = 0
        for sample in samples:
            if sample["__key__"] not in self._cache:
                keys.append(sample["__key__"])
                frames.append(sample["frames"][0])
            if len(keys) == batch_size:
                n += self._make(keys, torch.stack(frames), batch_size)
                keys, frames = [], []
        return n + (self._make(keys, torch.stack(frames), batch_size) if keys else 0)


class RobotGeneratedInputs:
    """The frozen robot VideoWorld AR model as a source of IDM inputs (issue 10).

    For the clip ``e{episode}_t{t}`` it rebuilds what the closed loop
    (:class:`videoworld.evaluate.robot_agent.VideoWorldAgent`) holds at step t: the frame tokens
    of the last K-1 steps up to t, the codes of the steps before t and the episode's
    instruction. The AR then generates step t's codes and the next frame, greedily. One
    difference from play: the earlier steps' codes are the LDM's export, where the closed loop
    feeds back the codes the AR generated at those steps.

    Label-free, like the AR: it reads ``tokens/``, ``codes/`` and the episodes' instructions.

    Args:
        ar_ckpt: checkpoint of a robot AR that generates codes and the next frame
            (``predict: codes+video``).
        tokenizer_ckpt: the frozen tokenizer that draws the AR's next frame (the robot AR
            configs keep none of their own; ``None``: the AR's ``tokenizer_ckpt``).
        data_dir: the robot data root (``tokens/<split>``, ``codes/<split>``, ``episodes/``).
        splits: the splits whose clips may be asked for.
        batch_size: histories generated per call of the AR (bounds memory, not results).
    """

    def __init__(
        self,
        ar_ckpt: str | Path,
        data_dir: str | Path,
        tokenizer_ckpt: str | Path | None = None,
        splits: tuple[str, ...] = ("train", "val"),
        batch_size: int = 64,
    ) -> None:
        path = Path(ar_ckpt)
        self.ar = load_ar(path, "ar", "robot", tokenizer_ckpt, NO_AR)
        layout = self.ar.layout
        if self.ar.cfg.domain != "robot" or layout.predict != "codes+video":
            raise ValueError(
                f"ar_ckpt {path} must be a robot AR that generates codes and the next frame "
                f"(domain robot, predict codes+video); it has domain {self.ar.cfg.domain!r}, "
                f"predict {self.ar.hparams.predict!r}"
            )
        if self.ar.tokenizer is None:
            raise ValueError(
                f"ar_ckpt {path} has no tokenizer_ckpt: set the IDM's tokenizer_ckpt (the robot "
                f"tokenizer's checkpoint) so the AR's next frames can be drawn"
            )
        self.keep = self.ar.cfg.steps - 1  # observed steps of the closed loop's history
        self.data_dir, self.splits, self.batch_size = Path(data_dir), splits, batch_size
        self._steps: dict[int, dict[int, tuple[np.ndarray, np.ndarray]]] | None = None
        self._instructions: dict[int, str] = {}
        self._cache: dict[str, tuple[Tensor, Tensor]] = {}

    def __len__(self) -> int:
        return len(self._cache)

    def _index(self) -> dict[int, dict[int, tuple[np.ndarray, np.ndarray]]]:
        """Episode -> step -> (frame ids of x_t [h, w], codes [H]), read once from the exports."""
        if self._steps is None:
            from videoworld.ar.robot_data import episode_of, read_instructions, step_of
            from videoworld.data.shards import decode_member, list_shards

            steps: dict[int, dict[int, list]] = {}
            for split in self.splits:
                for source, member in (("tokens", "tokens.npy"), ("codes", "codes.npy")):
                    shards = list_shards(self.data_dir / source / split)
                    if not shards:
                        raise FileNotFoundError(
                            f"no {source} shards in {self.data_dir / source / split}: run "
                            f"'make ldm DOMAIN=robot' (it exports tokens and codes)"
                        )
                    urls = [{"url": str(s)} for s in shards]
                    for s in tarfile_samples(urls, select_files=lambda f, m=member: f.endswith(m)):
                        arr = decode_member(member, s[member])
                        row = steps.setdefault(episode_of(s["__key__"]), {})
                        entry = row.setdefault(step_of(s["__key__"]), [None, None])
                        if source == "tokens":
                            entry[0] = arr[0]  # the clip's first frame: x_t
                        else:
                            entry[1] = arr
                self._instructions.update(read_instructions(self.data_dir / "episodes" / split))
            self._steps = {ep: {t: tuple(v) for t, v in row.items()} for ep, row in steps.items()}
        return self._steps

    def history(self, key: str) -> tuple[np.ndarray, np.ndarray | None, str]:
        """Clip ``key`` -> (frame ids [k, h, w] of steps t-k+1..t, codes [k-1, H] of the steps
        before t or ``None`` at k = 1, instruction), k = min(t + 1, K - 1) as in play."""
        from videoworld.ar.robot_data import episode_of, step_of

        ep, t = episode_of(key), step_of(key)
        row = self._index().get(ep)
        first = max(0, t - self.keep + 1)
        steps = range(first, t + 1)
        if row is None or any(s not in row or any(v is None for v in row[s]) for s in steps):
            raise KeyError(
                f"clip {key}: its history (steps {first}-{t}) is not in the tokens/codes exports "
                f"of {self.data_dir} ({', '.join(self.splits)}): re-run 'make ldm DOMAIN=robot'"
            )
        tokens = np.stack([row[s][0] for s in range(first, t + 1)])
        codes = np.stack([row[s][1] for s in range(first, t)]) if t > first else None
        return tokens, codes, self._instructions[ep]

    @torch.no_grad()
    def __call__(self, keys: list[str], current: Tensor) -> tuple[Tensor, Tensor]:
        """Clip ``keys`` [B] (``current``: their frames x_t, for the device) -> the AR's next
        frames uint8 [B, 3, S, S] and its code ids [B, H] of step t."""
        todo: dict[int, list[tuple[str, tuple]]] = {}  # by history length: one batch shape
        for k in dict.fromkeys(keys):
            if k not in self._cache:
                hist = self.history(k)
                todo.setdefault(len(hist[0]), []).append((k, hist))
        h, w = self.ar.cfg.grid
        for group in todo.values():
            for start in range(0, len(group), self.batch_size):
                part = group[start : start + self.batch_size]
                rows = [hist for _, hist in part]
                tokens = torch.from_numpy(np.stack([r[0] for r in rows]).astype(np.int64))
                past = None
                if rows[0][1] is not None:
                    past = torch.from_numpy(np.stack([r[1] for r in rows]).astype(np.int64))
                out = self.ar.generate_step(tokens, past, [r[2] for r in rows])
                ids = rearrange(out["next_tokens"], "b (h w) -> b h w", h=h, w=w)
                frames = self.ar.tokenizer.decode(ids).float().clamp(0, 1)
                nxt = (frames * 255).round().to(torch.uint8).cpu()
                for j, (key, _) in enumerate(part):
                    self._cache[key] = (nxt[j], out["codes"][j].cpu())
        nxt = torch.stack([self._cache[k][0] for k in keys]).to(current.device)
        codes = torch.stack([self._cache[k][1] for k in keys]).to(current.device)
        return nxt, codes
