"""The Go evaluation stage as a LightningModule (paper Sec. 5.1, Table 1).

``videoworld test --config configs/eval.yaml`` (``make eval``) streams the test positions and the
arena's seeds from :class:`~videoworld.evaluate.go_data.GoEvalData`:

- test positions (dataloader 0): every agent proposes a first-try move for x_t (the legal
  rate) and chooses the move it would play (its retries included: Best-Action Acc and
  Action-Value), scored against the stored GNU Go level 10 labels; a strip of the generated
  next frames beside the real ones.
- arena seeds (dataloader 1): each seed is one game of a pairing (each agent against each
  opponent, plus a ladder among the reference players so that Elo is anchored), colours
  alternating, played in parallel worker processes and saved as SGF.

At the end it fits Elo (GNU Go level 10 anchored, :mod:`videoworld.evaluate.elo`), compares
VideoWorld's Best-Action Acc with the video-only baseline's on the same positions (the paper's
central claim, :func:`~videoworld.evaluate.go_metrics.paired_difference`, on the chosen moves
and on the first proposals), writes ``eval.json`` (and each agent's hit per position, chosen
and first proposal, ``positions.json``) in the run folder, logs scalars to TensorBoard and
writes the report (:mod:`videoworld.evaluate.report`).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import lightning as L
import torch

from videoworld.ar.load import load_ar, require_ckpt
from videoworld.evaluate.agent import VideoWorldAgent, class_to_move, load_ldm
from videoworld.evaluate.arena import GameResult, run_arena, save_results, summarise
from videoworld.evaluate.elo import DEFAULT_ANCHOR, fit_elo
from videoworld.evaluate.go_metrics import MoveScores, board_of, paired_difference
from videoworld.evaluate.players import RandomPlayer
from videoworld.idm.reader import UNREADABLE, reader_moves

# Arena games are scored by area with every stone on the board counted alive (no dead-stone
# removal), so GNU Go must not pass while its opponent's dead stones still stand:
# --capture-all-dead makes it capture them first, and --chinese-rules scores by area as we do.
ARENA_GNUGO = "gnugo --mode gtp --level {level} --seed {seed} --capture-all-dead --chinese-rules"
OPPONENTS = {
    "random": {"kind": "random", "name": "random"},
    **{
        f"gnugo-l{lv}": {"kind": "gtp", "command": ARENA_GNUGO, "level": lv, "name": f"gnugo-l{lv}"}
        for lv in (1, 5, 10)
    },
}


class GoEvalModule(L.LightningModule):
    """Closed-loop and offline evaluation of VideoWorld and its baselines on 9x9 Go.

    Args:
        ar_ckpt: the VideoWorld AR checkpoint.
        tokenizer_ckpt: the frozen tokenizer of both ARs; ``None``: each AR's own (the path in
            its hparams, as it was at fit time).
        video_only_ckpt: the video-only baseline (``ldm: none``); ``None`` leaves it out.
        idm_ckpt: the IDM; with ``mover: reader`` it is not used.
        ldm_ckpt: the LDM, used by the video-only agent's IDM (its AR generates no codes: the
            IDM gets the LDM's codes of the current frame and the generated next frame) and by
            the likelihood mover (it names each legal move's code).
        mover: ``idm``, ``reader`` (the release's pixel reader) or ``likelihood`` (every legal
            move ranked by the AR's probability of its move code z^1, named by the LDM:
            :mod:`videoworld.evaluate.likelihood`; VideoWorld only, without ``symmetries`` or
            ``branch``: the video-only agent then keeps the IDM, with the ensemble settings).
        max_retries: candidates tried after an illegal first proposal (then pass): sampled,
            or with ``branch`` the pooled ranking's next moves.
        resample_pass: a proposed pass is resampled like an illegal move (the agent passes only
            when no candidate is a legal stone); ``False`` accepts the model's passes.
        branch: k > 0 pools the IDM's moves over the AR's k most likely first codes z^1 (each
            decoded greedily) instead of one greedy sample (:class:`VideoWorldAgent`); 0: greedy.
            VideoWorld only: the video-only AR generates no move code, and decodes greedily.
        eye_guard: refuse a candidate that fills one of the mover's own single-point eyes (the
            random player's rule; a Go rule of thumb, not learned from video: off by default).
            The legal rate still counts only illegal first proposals.
        symmetries: n > 1 averages each move's probabilities over the first n of the board's 8
            symmetries (a test-time ensemble, n times the generation per move); 1: off.
        opponents: arena opponents of each agent, names from :data:`OPPONENTS`.
        ladder: extra reference pairings played among opponents (anchor the Elo scale).
        arena_workers: processes playing games in parallel.
        arena_device: where the arena's agents run (``cpu``, or e.g. ``cuda`` for the paper
            tier's models; each worker process loads its own copy). The offline positions run on
            the trainer's device.
        report: where the markdown report goes (JSON and PNGs beside it).
    """

    def __init__(
        self,
        ar_ckpt: Path = Path("runs/go/ar/checkpoints/best.ckpt"),
        tokenizer_ckpt: Path | None = None,
        video_only_ckpt: Path | None = Path("runs/go/ar_video_only/checkpoints/best.ckpt"),
        idm_ckpt: Path | None = Path("runs/go/idm/checkpoints/best.ckpt"),
        ldm_ckpt: Path | None = Path("runs/go/ldm/checkpoints/best.ckpt"),
        mover: str = "idm",
        max_retries: int = 8,
        resample_pass: bool = True,
        branch: int = 0,
        eye_guard: bool = False,
        symmetries: int = 1,
        opponents: tuple[str, ...] = ("random", "gnugo-l1", "gnugo-l5", "gnugo-l10"),
        ladder: tuple[tuple[str, str], ...] = (
            ("random", "gnugo-l1"),
            ("gnugo-l1", "gnugo-l10"),
            ("gnugo-l5", "gnugo-l10"),
        ),
        arena_workers: int = 2,
        arena_device: str = "cpu",
        max_moves: int = 250,
        referee: bool = True,
        report: Path = Path("runs/go/report.md"),
        strip_size: int = 8,
        seed: int = 0,
    ) -> None:
        super().__init__()
        self.save_hyperparameters()
        for name in [*opponents, *(p for pair in ladder for p in pair)]:
            if name not in OPPONENTS:
                raise ValueError(f"unknown opponent {name!r}: choose from {sorted(OPPONENTS)}")
        self.agents: dict[str, VideoWorldAgent] = {}
        self.scores: dict[str, MoveScores] = {}
        self.games: list[GameResult] = []
        self.strip: list[torch.Tensor] = []
        self._random = RandomPlayer(seed=seed)

    # ------------------------------------------------------------------ setup
    def agent_specs(self) -> dict[str, dict[str, Any]]:
        hp = self.hparams
        specs = {
            "videoworld": {
                "kind": "videoworld",
                "ar_ckpt": str(hp.ar_ckpt),
                "tokenizer_ckpt": str(hp.tokenizer_ckpt) if hp.tokenizer_ckpt else None,
                "mover": hp.mover,
                "idm_ckpt": str(hp.idm_ckpt) if hp.idm_ckpt else None,
                "ldm_ckpt": str(hp.ldm_ckpt) if hp.ldm_ckpt else None,
                "max_retries": hp.max_retries,
                "resample_pass": hp.resample_pass,
                "branch": hp.branch,
                "eye_guard": hp.eye_guard,
                "symmetries": hp.symmetries,
                "device": hp.arena_device,
                "name": "videoworld",
            }
        }
        if hp.video_only_ckpt:
            specs["video-only"] = dict(
                specs["videoworld"], ar_ckpt=str(hp.video_only_ckpt), name="video-only"
            )
            if hp.mover == "likelihood":  # the video-only AR has no move code to rank
                specs["video-only"]["mover"] = "idm"
        return specs

    def setup(self, stage: str) -> None:
        from videoworld.idm.module import load_idm

        hp = self.hparams
        needs_idm = hp.mover in ("idm", "likelihood")
        idm = load_idm(require_ckpt(hp.idm_ckpt, "make idm", "IDM")) if needs_idm else None
        for name, spec in self.agent_specs().items():
            stage = "ar" if name == "videoworld" else "ar_video_only"
            ar = load_ar(spec["ar_ckpt"], stage, tokenizer_ckpt=spec["tokenizer_ckpt"])
            mover = spec["mover"]
            # the LDM names the likelihood mover's codes, and the video-only IDM's
            needs_ldm = mover == "likelihood" or (mover == "idm" and not ar.layout.with_codes)
            ldm = load_ldm(hp.ldm_ckpt) if needs_ldm else None
            self.agents[name] = VideoWorldAgent(
                ar,
                idm if mover != "reader" else None,
                mover=mover,
                max_retries=hp.max_retries,
                seed=hp.seed,
                ldm=ldm,
                resample_pass=hp.resample_pass,
                branch=hp.branch,
                eye_guard=hp.eye_guard,
                symmetries=hp.symmetries,
            )
            self.scores[name] = MoveScores()
        self.scores["random"] = MoveScores()

    def on_test_start(self) -> None:
        for agent in self.agents.values():  # not submodules: Lightning does not move them
            agent.to(self.device)

    # ------------------------------------------------------------------ steps
    def test_step(self, batch: Any, batch_idx: int, dataloader_idx: int = 0) -> None:
        if dataloader_idx == 0:
            self._positions(batch, batch_idx)
        else:
            self._arena(batch)

    def _positions(self, batch: dict, batch_idx: int) -> None:
        frames = batch["frames"].cpu()  # [B, 2, 3, S, S] uint8: x_t and the true x_{t+1}
        boards = [board_of(m) for m in batch["meta"]]
        # the game's move, read off the true next frame (evaluation may): the IDM's reader baseline
        played = [
            "unknown" if c == UNREADABLE else class_to_move(c, b.size)
            for b, c in zip(boards, reader_moves(frames[:, 0], frames[:, 1]).tolist())
        ]
        for name, agent in self.agents.items():
            out = agent.propose(frames[:, 0], boards=boards)
            moves = [
                class_to_move(i, b.size) for b, i in zip(boards, out["logits"].argmax(-1).tolist())
            ]
            first_legal = out.get("first_legal")  # the likelihood mover's first-try legality
            for i, (board, meta, move, real, key) in enumerate(
                zip(boards, batch["meta"], moves, played, batch["__key__"])
            ):
                legal = None if first_legal is None else bool(first_legal[i])
                chosen, _ = agent.decide(board, out, i, frames[i : i + 1, 0])  # what it plays
                self.scores[name].add(board, move, meta["oracle"], real, key, legal, chosen)
            if name == "videoworld" and batch_idx == 0:
                n = self.hparams.strip_size
                gen = (out["next_frame"][:n].clamp(0, 1) * 255).round().byte()
                self.strip = [frames[:n, 0], frames[:n, 1], gen]
        for board, meta, real, key in zip(boards, batch["meta"], played, batch["__key__"]):
            move = self._random.genmove(board)
            self.scores["random"].add(board, move, meta["oracle"], real, key)

    def pairings(self) -> list[tuple[dict, dict]]:
        pairs = [
            (spec, OPPONENTS[o])
            for spec in self.agent_specs().values()
            for o in self.hparams.opponents
        ]
        pairs += [(OPPONENTS[a], OPPONENTS[b]) for a, b in self.hparams.ladder]
        return pairs

    def _arena(self, seeds: list[int]) -> None:
        pairs = self.pairings()
        hp = self.hparams
        sgf_dir = Path(self.trainer.log_dir or ".") / "games"
        jobs = []
        for seed in seeds:
            i = seed - self.trainer.datamodule.first_seed
            a, b = pairs[i % len(pairs)]
            b = dict(b, seed=seed) if b.get("kind") in ("gtp", "random") else b
            a = dict(a, seed=seed + 1) if a.get("kind") in ("gtp", "random") else a
            black, white = (a, b) if (i // len(pairs)) % 2 == 0 else (b, a)
            jobs.append(
                dict(
                    black=black,
                    white=white,
                    game_id=seed,
                    max_moves=hp.max_moves,
                    referee=None
                    if not hp.referee
                    else "gnugo --mode gtp --level 1 --chinese-rules",
                    sgf_dir=sgf_dir,
                )
            )
        self.games.extend(run_arena(jobs, workers=hp.arena_workers, progress=False))

    # ------------------------------------------------------------------ results
    def on_test_epoch_end(self) -> None:
        results: dict[str, Any] = {"offline": {k: v.as_dict() for k, v in self.scores.items()}}
        for name, vals in results["offline"].items():
            for key, value in vals.items():
                self.log(f"test/{name}/{key}", float(value), add_dataloader_idx=False)
        if {"videoworld", "video-only"} <= self.scores.keys():  # the paper's claim, small
            claim = paired_difference(
                self.scores["videoworld"].hits, self.scores["video-only"].hits
            )
            results["claim"] = {"metric": "best_action_acc_pct", **claim}
            first = paired_difference(
                self.scores["videoworld"].first_hits, self.scores["video-only"].first_hits
            )
            results["claim_first"] = {"metric": "best_action_first_pct", **first}
            for key in ("diff_pct", "lo_pct", "hi_pct", "p_value"):
                self.log(f"test/claim/{key}", float(claim[key]), add_dataloader_idx=False)
                self.log(f"test/claim_first/{key}", float(first[key]), add_dataloader_idx=False)
        if self.games:
            played = [g for g in self.games if not g.void]
            results["arena"] = summarise(self.games)
            if any(DEFAULT_ANCHOR[0] in (g.black, g.white) for g in played):
                ratings = fit_elo([(g.black, g.white, g.score_of(g.black)) for g in played])
                results["elo"] = {n: vars(r) for n, r in ratings.items()}
                for n, r in ratings.items():
                    self.log(f"test/elo/{n}", r.elo, add_dataloader_idx=False)
            save_results(self.games, Path(self.trainer.log_dir or ".") / "games.json")
        log_dir = Path(self.trainer.log_dir or ".")
        log_dir.mkdir(parents=True, exist_ok=True)
        (log_dir / "eval.json").write_text(json.dumps(results, indent=1))
        # each agent's Best-Action hit per test position, to pair this run with another
        hits = {name: scores.hits for name, scores in self.scores.items()}
        hits |= {f"{name} (first)": scores.first_hits for name, scores in self.scores.items()}
        (log_dir / "positions.json").write_text(json.dumps(hits))
        from videoworld.evaluate.report import write_go_report

        write_go_report(results, self.strip, Path(self.hparams.report))
        if self.strip and self.logger is not None and hasattr(self.logger.experiment, "add_images"):
            # rows: x_t | true x_{t+1} | generated x_{t+1}
            rows = torch.cat([torch.cat(list(part), dim=-1) for part in self.strip], dim=-2)
            self.logger.experiment.add_images("test/strip", rows.unsqueeze(0), dataformats="NCHW")

    def configure_optimizers(self):
        return None
