"""The VideoWorld Go agent (paper Sec. 3.3 and 5.1): board -> frame -> tokens -> AR -> move.

For each move: render the board (the side to move shown as Black, as in training: for White the
stone colours are swapped), tokenize it with the frozen tokenizer, let the AR transformer
generate the latent codes and the next frame, and map them to a move with the IDM (``mover:
idm``) or with the release's pixel reader (``mover: reader``: the one new stone between
``read_board(x_t)`` and ``read_board(x_{t+1})``). The first candidate is greedy; when its move is
illegal the agent draws ``max_retries`` sampled candidates (temperature ``retry_temperature``) in
one batch and takes the first legal move among them, then passes. With ``resample_pass`` (the
default) a proposed pass is resampled the same way: the agent passes only when none of its
candidates is a legal move (a pass is legal, so without it a pass ends the search at once, and a
model that draws no new stone when unsure passes away the game). ``last_stats`` says whether the
first proposal was illegal (the engine counts it for the legal rate) or a pass.

``branch`` k > 0 reads the model's move distribution instead of one greedy sample: the AR's k
most likely first codes z^1 (which name the move, paper Sec. 3.2), each decoded greedily into
the rest of the codes and the next frame, each mapped by the IDM to move probabilities, are
pooled weighted by the AR's probability of their z^1 (renormalised over the k). The first
proposal is the pooled distribution's most likely move; the candidates after an illegal one are
its next most likely moves (up to ``max_retries``), not samples.

``eye_guard`` (off by default) also refuses a candidate that fills one of the mover's own
single-point eyes, as the random-legal player does. It is a Go rule of thumb written into the
engine, not learned from video; a refused first proposal is not counted as illegal.

``symmetries`` n > 1 (off by default) averages the move probabilities over the first n of the
board's 8 symmetries (:mod:`videoworld.go.augment`): the frame is turned or mirrored in pixels,
each copy goes through the whole pipeline in one batch, and each copy's move probabilities are
mapped back to the board as played before they are averaged. Go does not change under these
symmetries, so it is a test-time ensemble of the same model (AlphaGo Zero averages its
evaluations the same way); it reads no labels. As with ``branch``, the candidates after an
illegal first proposal are then the averaged distribution's next most likely moves, not new
samples (with the IDM; the reader's one-hot votes rank only the moves some copy read). The
generated frame and codes returned are the unturned copy's.

``mover: likelihood`` ranks every legal move by the AR's probability of its move code z^1, named
by the frozen LDM from the frame after the move (:mod:`videoworld.evaluate.likelihood`); it needs
the boards, the LDM and an AR with codes, and ignores ``symmetries`` and ``branch``.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from einops import rearrange, repeat

from videoworld.ar.load import load_ar, require_ckpt
from videoworld.evaluate.players import own_eye
from videoworld.go.augment import NUM_SYMMETRIES, symmetry_frames, symmetry_point
from videoworld.go.board import BLACK, WHITE, Board, Move
from videoworld.go.render import get_renderer, move_between, read_board

PASS = 81


def class_to_move(index: int, size: int = 9) -> Move:
    return None if index == size * size else (index // size, index % size)


def move_to_class(move: Move, size: int = 9) -> int:
    return size * size if move is None else move[0] * size + move[1]


def symmetry_classes(k: int, size: int = 9) -> torch.Tensor:
    """``perm[c]``: the move class that symmetry ``k`` sends class ``c`` to (a pass stays one)."""
    points = [class_to_move(c, size) for c in range(size * size + 1)]
    return torch.tensor([move_to_class(symmetry_point(p, k, size), size) for p in points])


def as_black(grid: np.ndarray, to_move: str) -> np.ndarray:
    """The grid as the model sees it: the side to move is Black."""
    if to_move == "b":
        return grid
    swapped = grid.copy()
    swapped[grid == BLACK], swapped[grid == WHITE] = WHITE, BLACK
    return swapped


def load_ldm(path: str | Path | None) -> Any:
    """The frozen LDM: the video-only agent's source of codes for its IDM (its AR generates none;
    the IDM gets the LDM's codes of the clip ``(x_t, x^_t+1, ..., x^_t+1)``)."""
    from videoworld.ldm.module import LDMModule

    if not path:
        raise ValueError("the video-only agent's IDM needs the LDM's codes: set ldm_ckpt")
    return LDMModule.load_from_checkpoint(
        require_ckpt(path, "make ldm", "LDM"), map_location="cpu"
    ).eval()


class VideoWorldAgent:
    """Batched move prediction for positions (offline metrics) and single moves (play)."""

    def __init__(
        self,
        ar: Any,
        idm: Any | None = None,
        mover: str = "idm",
        max_retries: int = 8,
        retry_temperature: float = 1.0,
        retry_top_k: int = 0,
        seed: int = 0,
        ldm: Any | None = None,
        resample_pass: bool = True,
        branch: int = 0,
        eye_guard: bool = False,
        symmetries: int = 1,
    ) -> None:
        if not 1 <= symmetries <= NUM_SYMMETRIES:
            raise ValueError(
                f"symmetries must be 1 (off) to {NUM_SYMMETRIES} (all of the board's), got "
                f"{symmetries}"
            )
        if mover not in ("idm", "reader", "likelihood"):
            raise ValueError(f"mover must be 'idm', 'reader' or 'likelihood', got {mover!r}")
        if mover == "likelihood":  # the ensemble settings are the IDM mover's: ignored here
            if ldm is None:
                raise ValueError("mover 'likelihood' needs the LDM: pass ldm=load_ldm(ldm_ckpt)")
            symmetries, branch = 1, 0
        self.symmetries = symmetries
        self._sym_perm = torch.stack([symmetry_classes(k) for k in range(symmetries)])
        if mover == "idm" and idm is None:
            raise ValueError("mover 'idm' needs an IDM checkpoint (or use mover: reader)")
        self.ar, self.idm, self.mover = ar.eval(), (idm.eval() if idm is not None else None), mover
        self.tokenizer = ar.tokenizer
        if self.tokenizer is None:
            raise ValueError(
                "the AR checkpoint has no tokenizer_ckpt: the agent needs it to see boards"
            )
        self.max_retries, self.retry_temperature, self.retry_top_k = (
            max_retries,
            retry_temperature,
            retry_top_k,
        )
        self.resample_pass = resample_pass
        self.eye_guard = eye_guard
        if branch < 0 or (branch > 0 and mover != "idm"):
            raise ValueError(
                f"branch must be >= 0 and needs mover 'idm' (move probabilities), got branch "
                f"{branch} with mover {mover!r}"
            )
        self.seed = seed
        self.generator = torch.Generator().manual_seed(seed)
        self.video_only = not ar.layout.with_codes
        # branch enumerates the move code z^1: a video-only AR (ldm: none) has none, and decodes
        # greedily (its first slot is a frame token; branching on it gained nothing, session 10)
        self.branch = 0 if self.video_only else branch
        self.ldm = ldm
        if self.video_only and mover == "idm" and ldm is None:
            raise ValueError(
                "this AR generates no codes (ldm: none): the IDM mover needs the LDM for them "
                "(pass ldm=load_ldm(ldm_ckpt), or use mover: reader)"
            )

    @property
    def device(self) -> torch.device:
        return self.ar.device

    def to(self, device: str | torch.device) -> VideoWorldAgent:
        """The models on ``device`` (the AR's tokenizer follows the AR); boards still come in and
        results go out on the CPU. The sampling generator restarts from ``seed`` there."""
        device = torch.device(device)
        for model in (self.ar, self.idm, self.ldm):
            if model is not None:
                model.to(device)
        self.generator = torch.Generator(device).manual_seed(self.seed)
        return self

    @torch.no_grad()
    def propose(
        self,
        frames: torch.Tensor,
        temperature: float = 0.0,
        top_k: int = 0,
        boards: list[Board] | None = None,
    ) -> dict[str, torch.Tensor]:
        """Frames uint8 [B, 3, S, S] of Black-to-move boards -> move ``logits`` [B, 82] (or reader
        moves as one-hot), the generated ``next_frame`` and ``codes``, all on the CPU whatever
        the models' device (with ``branch``: the log of the pooled move probabilities, and the
        most likely branch's frame and codes; with ``symmetries``: the log of the move
        probabilities averaged over the turned copies; with ``mover: likelihood`` the ``boards``
        are needed, illegal moves get -inf and ``first_legal`` [B] says whether the AR's most
        likely code is a legal move's, the first-try legality the engine counts)."""
        if self.mover == "likelihood":
            from videoworld.evaluate.likelihood import propose_likelihood

            return propose_likelihood(self, frames, boards, generate=True)
        if self.symmetries == 1:
            return self._propose(frames, temperature, top_k)
        copies, out = self.symmetry_copies(frames, temperature, top_k)
        b = frames.shape[0]
        codes = out["codes"]
        return {
            "logits": copies.mean(0).clamp_min(1e-12).log(),
            "next_frame": out["next_frame"][:b],
            "codes": None if codes is None else codes[:b],
        }

    def symmetry_copies(
        self, frames: torch.Tensor, temperature: float = 0.0, top_k: int = 0
    ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """Each turned copy's move probabilities, mapped back to the board as played:
        [symmetries, B, 82], and the turned batch's raw proposal (copy-major rows)."""
        n = self.symmetries
        hwc = rearrange(frames.cpu(), "b c y x -> b y x c").numpy()
        turned = np.stack([symmetry_frames(hwc, k) for k in range(n)])  # [n, B, S, S, 3]
        batch = torch.from_numpy(rearrange(turned, "n b y x c -> (n b) c y x")).contiguous()
        out = self._propose(batch, temperature, top_k)
        probs = rearrange(torch.softmax(out["logits"].float(), -1), "(n b) m -> n b m", n=n)
        # copy k's probability of the point that symmetry k sends class c to is class c's
        return torch.stack([probs[k][:, self._sym_perm[k]] for k in range(n)]), out

    def _propose(
        self, frames: torch.Tensor, temperature: float = 0.0, top_k: int = 0
    ) -> dict[str, torch.Tensor]:
        """:meth:`propose` for one orientation of each board."""
        frames = frames.to(self.device)
        tokens = self.tokenizer.encode(frames)
        k = self.branch if temperature <= 0 else 0
        gen = self.ar.generate_move(
            tokens,
            temperature=temperature,
            top_k=top_k,
            generator=self.generator if temperature > 0 else None,
            branch=k,
        )
        if k:
            frames = frames.repeat_interleave(k, 0)
        next_frame = gen["next_frame"]
        if self.mover == "reader":
            logits = torch.full((frames.shape[0], PASS + 1), -1e9)
            for i in range(frames.shape[0]):
                before = read_board(frames[i].permute(1, 2, 0).cpu().numpy()).grid
                after_img = (
                    (next_frame[i].clamp(0, 1) * 255).round().byte().permute(1, 2, 0).cpu().numpy()
                )
                move = move_between(before, read_board(after_img).grid)
                logits[i, PASS if move in (None, "unknown") else move_to_class(move)] = 0.0
        else:
            codes = gen.get("codes")
            if codes is None:  # video-only AR: the LDM's codes of (x_t, x^_t+1 held)
                pred = (next_frame.clamp(0, 1) * 255).round().byte()
                clip = torch.cat(
                    [frames[:, None], repeat(pred, "b c y x -> b t c y x", t=self.ldm.H)], 1
                )
                codes = self.ldm.codes(clip)
            logits = self.idm.predict_move(next_frame, codes, frames)
        logits, next_frame, codes = logits.cpu(), next_frame.cpu(), gen.get("codes")
        codes = None if codes is None else codes.cpu()
        if k:  # pool the branches' move probabilities, weighted by P(z^1) within the top k
            weight = torch.softmax(gen["branch_logprob"].float().cpu(), -1)
            probs = rearrange(torch.softmax(logits.float(), -1), "(b k) m -> b k m", k=k)
            logits = torch.einsum("bk,bkm->bm", weight, probs).clamp_min(1e-12).log()
            next_frame = next_frame[::k]
            codes = None if codes is None else codes[::k]
        return {"logits": logits, "next_frame": next_frame, "codes": codes}

    def render(self, board: Board) -> torch.Tensor:
        grid = as_black(board.grid, board.to_move)
        img = get_renderer(self.tokenizer.hparams.image_size, board.size).render(grid)
        return torch.from_numpy(img).permute(2, 0, 1).unsqueeze(0).contiguous()

    def choose(self, board: Board) -> tuple[Move, dict[str, Any]]:
        """A legal move for the side to move (pass after ``max_retries`` failed candidates)."""
        start = time.perf_counter()
        frame = self.render(board)
        if self.mover == "likelihood":  # it ranks the legal moves: no frame is generated
            from videoworld.evaluate.likelihood import propose_likelihood

            out = propose_likelihood(self, frame, [board], generate=False)
        else:
            out = self.propose(frame)
        move, stats = self.decide(board, out, 0, frame)
        stats["ms"] = (time.perf_counter() - start) * 1e3
        return move, stats

    def decide(
        self, board: Board, out: dict[str, Any], i: int = 0, frame: torch.Tensor | None = None
    ) -> tuple[Move, dict[str, Any]]:
        """The move :meth:`choose` plays for row ``i`` of :meth:`propose`'s output ``out``: its
        first proposal, or after an illegal one (or a pass, with ``resample_pass``) the next
        candidates, then a pass. ``frame`` (row i's frame, [1, 3, S, S]) is needed only where
        the candidates are new samples (no ensemble); the offline metrics score this move."""
        if self.mover == "likelihood":
            from videoworld.evaluate.likelihood import decide_likelihood

            return decide_likelihood(self, board, out["scores"][i])
        logits = out["logits"][i]
        first = class_to_move(int(logits.argmax()), board.size)
        stats = {
            "first_try_illegal": first is not None and not board.is_legal(first),
            "first_try_pass": first is None,
            "retries": 0,
        }
        move = self._accept(first, board)  # with eye_guard a legal eye-filling move is refused
        if move is None and self.max_retries > 0 and (first is not None or self.resample_pass):
            pooled = self.branch or (self.symmetries > 1 and self.mover == "idm")
            if pooled:  # the pooled distribution's next most likely moves
                ranked = logits.argsort(descending=True)[1 : 1 + self.max_retries].tolist()
            else:
                if frame is None:
                    raise ValueError("sampled retries need the position's frame: pass frame")
                batch = frame.expand(self.max_retries, -1, -1, -1)
                sampled = self.propose(batch, self.retry_temperature, self.retry_top_k)["logits"]
                ranked = sampled.argmax(-1).tolist()
            for k, idx in enumerate(ranked):
                stats["retries"] = k + 1
                cand = class_to_move(idx, board.size)
                if cand is None and not self.resample_pass:
                    break
                move = self._accept(cand, board)
                if move is not None:
                    break
        return move, stats

    def _accept(self, move: Move, board: Board) -> Move:
        """``move`` when it is a legal stone (with ``eye_guard``: not in one of the mover's own
        single-point eyes), else ``None`` (a pass, or go on to the next)."""
        if move is None or not board.is_legal(move):
            return None
        return None if self.eye_guard and own_eye(board, move, board.to_move) else move


def eval_model_args(config: str | Path | None = None) -> dict[str, Any]:
    """``model.init_args`` of an eval config (interpolations resolved), default configs/eval.yaml."""
    from omegaconf import OmegaConf

    path = Path(config or "configs/eval.yaml")
    if not path.is_file():
        raise FileNotFoundError(
            f"eval config {path} not found: pass --config or --ar-ckpt/--idm-ckpt"
        )
    cfg = OmegaConf.to_container(OmegaConf.load(path), resolve=True)
    return dict(cfg["model"]["init_args"])


class VideoWorldPlayer:
    """The agent as an arena / GTP player, built from checkpoint paths (picklable spec)."""

    def __init__(
        self,
        ar_ckpt: str | None = None,
        idm_ckpt: str | None = None,
        mover: str | None = None,
        max_retries: int | None = None,
        resample_pass: bool | None = None,
        seed: int = 0,
        name: str = "videoworld",
        config: str | None = None,
        threads: int = 1,
        ldm_ckpt: str | None = None,
        branch: int | None = None,
        eye_guard: bool | None = None,
        symmetries: int | None = None,
        tokenizer_ckpt: str | None = None,
        device: str = "cpu",
    ) -> None:
        """Unset arguments come from ``config`` (an eval YAML, default ``configs/eval.yaml``:
        its ``model.init_args``), whose paths follow ``$VW_RUNS`` (the main job's ``runs/go``).
        The config's ``tokenizer_ckpt`` is used only with its ``ar_ckpt``; an ``ar_ckpt`` given
        here keeps its own tokenizer unless ``tokenizer_ckpt`` is given too. ``device``: where
        the models run (the arena's ``arena_device``)."""
        spec = eval_model_args(config)
        if tokenizer_ckpt is None and ar_ckpt is None:  # the config's paths go together
            tokenizer_ckpt = spec.get("tokenizer_ckpt")
        ar_ckpt = ar_ckpt or spec["ar_ckpt"]
        idm_ckpt = idm_ckpt or spec.get("idm_ckpt")
        mover = mover or spec.get("mover", "idm")
        max_retries = spec.get("max_retries", 8) if max_retries is None else max_retries
        if resample_pass is None:
            resample_pass = spec.get("resample_pass", True)
        branch = spec.get("branch", 0) if branch is None else branch
        eye_guard = spec.get("eye_guard", False) if eye_guard is None else eye_guard
        symmetries = spec.get("symmetries", 1) if symmetries is None else symmetries

        torch.set_num_threads(threads)
        self.name = name
        ar = load_ar(ar_ckpt, tokenizer_ckpt=tokenizer_ckpt)
        idm = ldm = None
        if mover == "likelihood":
            ldm = load_ldm(ldm_ckpt or spec.get("ldm_ckpt"))
        if mover == "idm":
            from videoworld.idm.module import load_idm

            idm = load_idm(require_ckpt(idm_ckpt, "make idm", "IDM"))
            if not ar.layout.with_codes:
                ldm = load_ldm(ldm_ckpt or spec.get("ldm_ckpt"))
        self.agent = VideoWorldAgent(
            ar,
            idm,
            mover=mover,
            max_retries=max_retries,
            seed=seed,
            ldm=ldm,
            resample_pass=resample_pass,
            branch=branch,
            eye_guard=eye_guard,
            symmetries=symmetries,
        ).to(device)
        self.last_stats: dict[str, Any] = {}

    def reset(self, size: int, komi: float) -> None:
        if size != 9:
            raise ValueError(f"board size {size}: the model was trained on 9x9")

    def genmove(self, board: Board) -> Move:
        move, self.last_stats = self.agent.choose(board)
        return move

    def observe(self, colour: str, move: Move) -> None:
        pass

    def close(self) -> None:
        pass
