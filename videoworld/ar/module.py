"""LightningModule of the AR transformer stage (paper Sec. 3.3, Table A.1, Table A.2).

Next-token cross-entropy over the layouts of :mod:`videoworld.ar.vocab`, with the loss only on the
targets the layout marks (everything after the first image; ``predict`` picks frame and/or code
targets). With ``constrained_loss`` (default) each target's softmax covers only its kind's id range
(frame ids at frame positions, code ids at code positions) -- the same distribution constrained
decoding samples from -- and the forced specials carry no loss; ``constrained_loss: false`` is the
release's softmax over the whole joint vocabulary. TensorBoard: loss and accuracy per token type,
the learning rate, and every ``image_every_n_steps`` an image strip (x_t | true x_{t+1} |
generated x_{t+1}) when a frozen tokenizer is given.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import lightning as L
import torch
import torch.nn.functional as F
from einops import rearrange, reduce

from videoworld.ar.config import DOMAINS, LayoutConfig, OptimConfig, as_dataclass, check_history
from videoworld.ar.generate import Sampling, generate, generate_branched
from videoworld.ar.model import Transformer, TransformerConfig
from videoworld.ar.tokenizer import load_frozen_tokenizer
from videoworld.ar.vocab import (
    CODE,
    FRAME,
    INSTR,
    KIND_NAMES,
    SPECIAL,
    GoLayout,
    RobotLayout,
    Vocab,
    WordVocab,
)

LDM_MODES = ("codes", "none")
# Go: check x_t's tokens as the guess for x_{t+1} only up to this many decoded rows (boards x
# branches). Past it the forward calls are no longer overhead-bound, and a block costs about
# what the slot-by-slot steps it saves cost (main job's AR, one thread, with the guess against
# without: 42 / 160 ms at 1 board, 200 / 210 at 8, 914 / 555 at 32; docs/BENCHMARKS.md, "AR
# transformer", session 18).
SPECULATIVE_MAX_ROWS = 8
DEFAULT_MODEL, DEFAULT_LAYOUT, DEFAULT_OPTIM = TransformerConfig(), LayoutConfig(), OptimConfig()


def _plain(obj) -> dict:
    return json.loads(json.dumps(asdict(obj)))


class ARModule(L.LightningModule):
    """The auto-regressive transformer of VideoWorld (Sec. 3.3): learns p(codes, x_{t+1} | x_t)
    by next-token prediction over frame tokens and LDM latent codes, and generates a move's codes
    and next frame (:meth:`generate_move`) for the IDM / Go reader.

    Args:
        model: decoder sizes.
        layout: upstream vocabularies and step sizes.
        optim: AdamW and its schedule (paper tier: Table A.1).
        predict: ``codes+video`` (VideoWorld), ``codes`` or ``video`` (Table A.2).
        ldm: ``codes`` or ``none`` (the video-only transformer baseline; needs ``predict: video``).
        constrained_loss: softmax over the target kind's range only (see the module docstring).
        code_weight: loss weight of each code target against a frame target's 1 (the loss is
            the weighted mean). 1 weighs every target alike, as plain next-token prediction
            does; Go's move is then one code target among 69 (session 31 measured 8: the codes
            gain, the frames and the agent's moves lose; docs/BENCHMARKS.md, "Go main job").
        tokenizer_ckpt: frozen tokenizer checkpoint, used to decode generated frames (image strips,
            ``next_frame``); loaded in ``setup`` or on first use; ``null`` to go without.
        image_every_n_steps: training steps between image strips.
        num_images: samples per image strip.
        gen_val_batches: validation batches on which moves are generated (greedy) and scored.
        compile: run the training loss through ``torch.compile`` (fused RMSNorm / SwiGLU /
            rotary kernels; the first step compiles for ~30 s on CPU, so tests leave it off).
            Generation and the checkpoint use the plain module. Single device or DDP; with
            FSDP leave it off (the compiled net would bypass FSDP's sharded wrapper).
    """

    def __init__(
        self,
        model: TransformerConfig = DEFAULT_MODEL,
        layout: LayoutConfig = DEFAULT_LAYOUT,
        optim: OptimConfig = DEFAULT_OPTIM,
        predict: str = "codes+video",
        ldm: str = "codes",
        constrained_loss: bool = True,
        code_weight: float = 1.0,
        tokenizer_ckpt: Path | None = None,
        image_every_n_steps: int = 500,
        num_images: int = 4,
        gen_val_batches: int = 2,
        compile: bool = False,
    ) -> None:
        super().__init__()
        model, layout = as_dataclass(TransformerConfig, model), as_dataclass(LayoutConfig, layout)
        optim = as_dataclass(OptimConfig, optim)
        self.save_hyperparameters()
        self.hparams.update(model=_plain(model), layout=_plain(layout), optim=_plain(optim))
        if ldm not in LDM_MODES:
            raise ValueError(f"ldm={ldm!r} is not known: use one of {LDM_MODES}")
        if ldm == "none" and predict != "video":
            raise ValueError(
                f"ldm: none has no codes, so predict={predict!r} cannot work: set predict: video"
            )
        if code_weight <= 0:
            raise ValueError(f"code_weight must be > 0 (1: the plain mean), got {code_weight}")
        if layout.domain not in DOMAINS:
            raise ValueError(f"layout.domain={layout.domain!r} is not known: use one of {DOMAINS}")
        self.cfg, self.optim_cfg = layout, optim
        self.vocab = Vocab(layout.frame_vocab, layout.code_vocab if "codes" in predict else 0)
        if layout.domain == "go":
            self.layout = GoLayout(self.vocab, layout.H, layout.tokens_per_frame, predict)
            self.words = None
        else:
            self.layout = RobotLayout(
                self.vocab, layout.H, layout.tokens_per_frame, layout.steps, predict
            )
            self.words = WordVocab(layout.words)
        if self.layout.seq_len > model.max_seq_len:
            raise ValueError(
                f"sequences have {self.layout.seq_len} positions > model.max_seq_len {model.max_seq_len}"
            )
        self.net = Transformer(model, self.vocab.size, len(self.words) if self.words else 0, INSTR)
        self.template = self.layout.template()
        keep, kinds = self.layout.loss_mask(), self.layout.kinds[1:]
        scored = (FRAME, CODE) if constrained_loss else (SPECIAL, FRAME, CODE)
        self.target_pos = {k: torch.nonzero(keep & (kinds == k)).flatten() for k in scored}
        self.target_pos = {k: v for k, v in self.target_pos.items() if len(v)}
        # kept absolute: a relative path (the configs' default, runs/go/...) would resolve against
        # whatever directory the checkpoint is loaded from, and could load another run's tokenizer
        self.hparams["tokenizer_ckpt"] = (
            None if tokenizer_ckpt is None else str(Path(tokenizer_ckpt).absolute())
        )
        # not submodules: kept out of the AR checkpoint (the compiled net shares its parameters)
        self._frozen: dict = {"tokenizer": None, "compiled": None}

    def setup(self, stage: str) -> None:
        """Load the frozen tokenizer when a run starts (a missing checkpoint fails here, early)."""
        if self.hparams.compile and "FSDP" in type(self.trainer.strategy).__name__:
            raise ValueError(
                "model.init_args.compile: true bypasses FSDP's sharded wrapper: set it to false "
                "or use trainer.strategy: ddp"
            )
        self.tokenizer  # noqa: B018

    @property
    def tokenizer(self):
        """The frozen tokenizer (loaded on first use from ``tokenizer_ckpt``), or None."""
        path = self.hparams.tokenizer_ckpt
        if self._frozen["tokenizer"] is None and path:
            self._frozen["tokenizer"] = load_frozen_tokenizer(path, self.cfg)
        tok = self._frozen["tokenizer"]
        return tok.to(self.device) if tok is not None else None

    # -- sequences and loss --------------------------------------------------------------------
    def sequence(self, batch: dict) -> tuple[torch.Tensor, torch.Tensor | None]:
        """Batch -> (ids [B, L], instruction word ids or None), checking ids against the layout."""
        tokens, codes = batch["tokens"], batch.get("codes")
        if tokens.numel() and int(tokens.max()) >= self.cfg.frame_vocab:
            raise ValueError(
                f"frame token id {int(tokens.max())} >= layout.frame_vocab {self.cfg.frame_vocab}: set "
                f"model.init_args.layout.frame_vocab to the tokenizer's codebook_size"
            )
        if self.layout.with_codes:
            if codes is None:
                raise ValueError(
                    "predict includes codes but the batch has none: set data.init_args.ldm: codes"
                )
            if (
                codes.shape[-1] != self.cfg.H
                or int(codes.max()) >= self.cfg.code_vocab
                or int(codes.min()) < 0
            ):
                raise ValueError(
                    f"codes of shape {tuple(codes.shape)} with ids in [{int(codes.min())}, {int(codes.max())}] do not "
                    f"fit layout.H={self.cfg.H}, layout.code_vocab={self.cfg.code_vocab}: match the LDM's H and num_codes"
                )
        if self.cfg.domain == "robot":
            check_history(tokens.shape[1], self.cfg.steps, exact=True)
            tokens = rearrange(tokens, "b k ... -> b k (...)")
            words = self.words.encode(batch["instruction"], self.cfg.max_words).to(tokens.device)
            return self.layout.build(tokens, codes), words
        return self.layout.build(rearrange(tokens, "b t h w -> b t (h w)"), codes), None

    def loss(self, batch: dict) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """Next-token cross-entropy over the scored targets, each code target weighted
        ``code_weight`` (weighted mean), and per-kind loss / accuracy (unweighted)."""
        ids, words = self.sequence(batch)
        hidden = self._trunk()(ids[:, :-1], words=words)
        targets = ids[:, 1:]
        total, count, logs = hidden.new_zeros((), dtype=torch.float32), 0, {}
        for kind, pos in self.target_pos.items():
            pos = pos.to(ids.device)
            lo, hi = (
                self.vocab.range(kind) if self.hparams.constrained_loss else (0, self.vocab.size)
            )
            logits = self.net.logits(hidden[:, pos], lo, hi).float()
            tgt = targets[:, pos] - lo
            ce = F.cross_entropy(
                rearrange(logits, "b n v -> (b n) v"), tgt.flatten(), reduction="sum"
            )
            weight = self.hparams.code_weight if kind == CODE else 1.0
            total, count = total + weight * ce, count + weight * tgt.numel()
            name = KIND_NAMES[kind]
            logs[f"loss_{name}"] = ce.detach() / tgt.numel()
            right = (logits.argmax(-1) == tgt).float()
            logs[f"acc_{name}"] = right.mean()
            # accuracy per code step h, averaged over the robot's K steps (Go: h=1 is the move)
            if kind == CODE and right.shape[1] % self.cfg.H == 0:
                per_h = reduce(right, "b (k h) -> h", "mean", h=self.cfg.H)
                logs |= {f"acc_code_h{h + 1}": a for h, a in enumerate(per_h)}
        return total / max(count, 1), logs

    def _trunk(self):
        """The transformer for the loss: compiled on first use with ``compile: true``."""
        if not self.hparams.compile:
            return self.net
        if self._frozen["compiled"] is None:
            self._frozen["compiled"] = torch.compile(self.net, dynamic=False)
        return self._frozen["compiled"]

    def training_step(self, batch: dict, batch_idx: int) -> torch.Tensor:
        loss, logs = self.loss(batch)
        bs = batch["tokens"].shape[0]
        self.log("train/loss", loss, prog_bar=True, batch_size=bs)
        self.log_dict({f"train/{k}": v for k, v in logs.items()}, batch_size=bs)
        self.log("train/lr", self.optimizers().param_groups[0]["lr"], batch_size=bs)
        return loss

    def validation_step(self, batch: dict, batch_idx: int) -> None:
        loss, logs = self.loss(batch)
        bs = batch["tokens"].shape[0]
        self.log("val/loss", loss, prog_bar=True, batch_size=bs)
        self.log_dict({f"val/{k}": v for k, v in logs.items()}, batch_size=bs)
        if self.cfg.domain == "go" and batch_idx < self.hparams.gen_val_batches:
            tokens = batch["tokens"]
            out = self.generate_move(tokens[:, 0], decode=False)
            if "codes" in out:
                self.log(
                    "val/gen_acc_code",
                    (out["codes"] == batch["codes"]).float().mean(),
                    batch_size=bs,
                )
            if "next_tokens" in out:
                same = out["next_tokens"] == tokens[:, 1]
                self.log("val/gen_acc_frame", same.float().mean(), batch_size=bs)
                self.log(
                    "val/gen_exact_frame", same.flatten(1).all(1).float().mean(), batch_size=bs
                )
            if batch_idx == 0 and not self.trainer.sanity_checking:
                self.log_strip(batch, "val/strip")

    def on_validation_epoch_end(self) -> None:
        if (
            self.trainer.sanity_checking
            or not self.trainer.is_global_zero
            or self.trainer.log_dir is None
        ):
            return
        metrics = {
            k: float(v) for k, v in self.trainer.callback_metrics.items() if k.startswith("val/")
        }
        metrics["step"] = int(self.global_step)
        path = Path(self.trainer.log_dir) / "metrics.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(metrics, indent=1, sort_keys=True))

    def on_train_batch_end(self, outputs, batch: dict, batch_idx: int) -> None:
        every = self.hparams.image_every_n_steps
        if every > 0 and self.global_step % every == 0:
            self.log_strip(batch, "train/strip")

    # -- generation ----------------------------------------------------------------------------
    @torch.no_grad()
    def generate_move(
        self,
        tokens_xt: torch.Tensor,
        temperature: float = 0.0,
        top_k: int = 0,
        generator: torch.Generator | None = None,
        use_cache: bool = True,
        decode: bool = True,
        speculative: bool | None = None,
        branch: int = 0,
    ) -> dict[str, torch.Tensor]:
        """One Go move from boards ``tokens_xt`` [B, h, w] -> ``codes`` [B, H] (unless
        ``predict: video``), ``next_tokens`` [B, h, w] (unless ``predict: codes``) and, with a
        tokenizer, ``next_frame`` [B, 3, S, S] in [0, 1]. Greedy by default; ``temperature`` > 0
        samples, optionally from the ``top_k`` most likely ids. ``speculative`` (greedy with the
        cache only): check x_t's tokens as the guess for x_{t+1} in blocks (same output, fewer
        forward calls); ``None``: only when at most ``SPECULATIVE_MAX_ROWS`` rows are decoded.
        ``branch`` k > 0: the k most likely ids of the first generated slot (z^1, the move, with
        codes; else the next frame's first token), each continued greedily:
        every output has B * k rows (row ``b * k + i``: board b's i-th branch), and
        ``branch_logprob`` [B, k] holds the branches' log-probabilities."""
        if self.cfg.domain != "go":
            raise ValueError(
                "generate_move is for the Go layout: use generate_step for robot sequences"
            )
        was_training = self.training
        self.eval()
        prefix = self.layout.prefix(rearrange(tokens_xt.to(self.device).long(), "b h w -> b (h w)"))
        if speculative is None:
            speculative = tokens_xt.shape[0] * max(branch, 1) <= SPECULATIVE_MAX_ROWS
        greedy_cached = speculative and temperature <= 0 and use_cache  # where a guess is used
        draft = self.layout.draft(tokens_xt.to(self.device)) if greedy_cached else None
        logprob = None
        if branch > 0:
            if temperature > 0:
                raise ValueError(
                    "branch enumerates z^1 and decodes the rest greedily: temperature 0"
                )
            out, logprob = generate_branched(
                self.net, prefix, self.template, branch, use_cache, draft
            )
        else:
            sampling = Sampling(temperature, top_k)
            out = generate(
                self.net, prefix, self.template, sampling, None, use_cache, generator, draft
            )
        res = self.layout.split_generated(out)
        if logprob is not None:
            res["branch_logprob"] = logprob
        if "next_tokens" in res:
            h, w = self.cfg.grid
            res["next_tokens"] = rearrange(res["next_tokens"], "b (h w) -> b h w", h=h, w=w)
            if decode and self.tokenizer is not None:
                res["next_frame"] = self.tokenizer.decode(res["next_tokens"]).float().clamp(0, 1)
        self.train(was_training)
        return res

    @torch.no_grad()
    def generate_step(
        self,
        tokens: torch.Tensor,
        codes: torch.Tensor | None,
        instruction: list[str],
        temperature: float = 0.0,
        top_k: int = 0,
        generator: torch.Generator | None = None,
        speculative: bool = True,
    ) -> dict[str, torch.Tensor]:
        """One robot step from a history: ``tokens`` [B, k, ...] frame ids of steps 1..k,
        ``codes`` [B, k-1, H] -> ``codes`` [B, H] of step k and ``next_tokens`` [B, n] of step k+1.
        ``speculative`` (greedy only): step k's tokens are checked as the guess for step k+1's
        (same output, fewer forward calls), on by default: since each
        row mends its own first disagreement (:mod:`videoworld.ar.generate`), checking pays at
        the eval's batches too (session 33, the main job's AR, 2 threads,
        ``benchmarks/robot_generate.py``: 1.87x at batch 1, 1.29x at 12, 1.27x at 24, 1.17x at
        48, the same ids in each)."""
        if self.cfg.domain != "robot":
            raise ValueError("generate_step is for the robot layout: use generate_move for Go")
        was_training = self.training
        self.eval()
        tokens = rearrange(tokens.to(self.device).long(), "b k ... -> b k (...)")
        codes = codes.to(self.device) if codes is not None else None
        words = self.words.encode(instruction, self.cfg.max_words).to(self.device)
        prefix = self.layout.prefix(tokens, codes)
        if prefix.shape[1] + len(self.template) > self.layout.seq_len:
            raise ValueError(
                f"a history of {tokens.shape[1]} steps generates past the {self.layout.seq_len} "
                f"positions of a {self.cfg.steps}-step training sequence: feed at most "
                f"{self.cfg.steps - 1} steps"
            )
        draft = self.layout.draft(tokens[:, -1]) if speculative and temperature <= 0 else None
        out = generate(
            self.net,
            prefix,
            self.template,
            Sampling(temperature, top_k),
            words,
            True,
            generator,
            draft,
        )
        self.train(was_training)
        return self.layout.split_generated(out)

    @torch.no_grad()
    def log_strip(self, batch: dict, tag: str) -> None:
        """TensorBoard image: one row per sample, x_t | true x_{t+1} | generated x_{t+1}."""
        tok = self.tokenizer
        if (
            tok is None
            or self.cfg.domain != "go"
            or not self.layout.with_next
            or self.logger is None
        ):
            return
        tokens = batch["tokens"][: self.hparams.num_images]
        gen = self.generate_move(tokens[:, 0])["next_frame"]
        xt, xt1 = (tok.decode(tokens[:, i]).float().clamp(0, 1) for i in (0, 1))
        strip = rearrange(torch.stack([xt, xt1, gen]), "col b c h w -> c (b h) (col w)")
        experiment = getattr(self.logger, "experiment", None)
        if hasattr(experiment, "add_image"):
            experiment.add_image(tag, strip.cpu(), self.global_step)

    # -- optimiser -----------------------------------------------------------------------------
    def configure_optimizers(self):
        return self.optim_cfg.optimizers(list(self.net.parameters()), self.trainer.max_steps)
