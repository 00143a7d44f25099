"""The AR transformer's joint vocabulary and sequence layouts (paper Sec. 3.3, release layout).

One id space, three disjoint ranges, in this order::

    [0, NUM_SPECIALS)                              specials: <bos> <pad> <im_start> <im_end>
                                                             <act_start> <act_end> <instr>
    [frame_offset, frame_offset + frame_vocab)      frame tokens (the tokenizer's FSQ codebook)
    [code_offset,  code_offset + code_vocab)        latent codes (the LDM's FSQ codebook)

``<instr>`` is a placeholder: its input embedding is replaced by the instruction embedding (robot
layout); it is never a target.

**Latent codes share one range for all H steps.** The LDM quantises every z^h with the same FSQ
(one codebook), so code c means the same quantised vector whatever h is; the step is known from
the code's position in the fixed layout (the model sees it through RoPE). Per-step ranges would
multiply the output rows by H (5 x 64,000 extra rows for the paper's H=5), give each row 1/H of
the training signal, and buy nothing the position does not already tell the model.

Layouts (all sequences of a batch have the same layout, so no padding is needed):

- Go (:class:`GoLayout`), as the release: ``<im_start> [x_t] <im_end> <act_start> [H codes]
  <act_end> <im_start> [x_{t+1}] <im_end>``; the first image is context, the loss is on
  everything after it.
- Robot (:class:`RobotLayout`), K steps of ``<instr> <im_start> [frame] <im_end> <act_start>
  [H codes] <act_end>``; the loss is on everything after the first image, never on ``<instr>``.

``predict`` selects what is learnt (Table A.2): ``codes+video`` (VideoWorld), ``codes`` (Go:
the sequence stops after ``<act_end>``; robot: later frames stay as context without loss) and
``video`` (no codes in the sequence at all: the video-only transformer of Table 1, which is also
what ``ldm: none`` trains).
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import torch

SPECIALS = ("<bos>", "<pad>", "<im_start>", "<im_end>", "<act_start>", "<act_end>", "<instr>")
BOS, PAD, IM_START, IM_END, ACT_START, ACT_END, INSTR = range(len(SPECIALS))
NUM_SPECIALS = len(SPECIALS)

#: token kinds; a target's kind decides which range its logits cover (constrained loss/decoding)
SPECIAL, FRAME, CODE = 0, 1, 2
KIND_NAMES = {SPECIAL: "special", FRAME: "frame", CODE: "code"}
PREDICT_MODES = ("codes+video", "codes", "video")


@dataclass(frozen=True)
class Vocab:
    """The id ranges of the joint vocabulary (see the module docstring)."""

    frame_vocab: int
    code_vocab: int

    @property
    def frame_offset(self) -> int:
        return NUM_SPECIALS

    @property
    def code_offset(self) -> int:
        return NUM_SPECIALS + self.frame_vocab

    @property
    def size(self) -> int:
        return self.code_offset + self.code_vocab

    def range(self, kind: int) -> tuple[int, int]:
        """``[lo, hi)`` of the ids of one kind."""
        if kind == SPECIAL:
            return 0, NUM_SPECIALS
        if kind == FRAME:
            return self.frame_offset, self.code_offset
        if kind == CODE:
            return self.code_offset, self.size
        raise ValueError(f"unknown token kind {kind!r} (use SPECIAL, FRAME or CODE)")

    def kind_of(self, ids: torch.Tensor) -> torch.Tensor:
        return (ids >= self.frame_offset).long() + (ids >= self.code_offset).long()


@dataclass(frozen=True)
class Slot:
    """One position to generate: ``forced`` id (a special the layout puts there) or a free
    position sampled within ``[lo, hi)`` (constrained decoding)."""

    forced: int | None = None
    lo: int = 0
    hi: int = 0
    kind: int = SPECIAL


def _check_predict(predict: str) -> None:
    if predict not in PREDICT_MODES:
        raise ValueError(f"predict={predict!r} is not known: use one of {PREDICT_MODES}")


def _pieces_to_ids(pieces: Sequence[torch.Tensor | int], batch: int, device) -> torch.Tensor:
    cols = []
    for p in pieces:
        if isinstance(p, int):
            cols.append(torch.full((batch, 1), p, dtype=torch.long, device=device))
        else:
            cols.append(p.reshape(batch, -1).long())
    return torch.cat(cols, dim=1)


class GoLayout:
    """Go sequence builder: one move (x_t, its H latent codes, x_{t+1}) per sequence.

    Args:
        vocab: the id ranges.
        H: latent codes per move (the LDM's H).
        tokens_per_frame: h*w tokens of one board image.
        predict: ``codes+video``, ``codes`` or ``video`` (see the module docstring).
    """

    def __init__(self, vocab: Vocab, H: int, tokens_per_frame: int, predict: str) -> None:
        _check_predict(predict)
        self.vocab, self.H, self.n, self.predict = vocab, H, tokens_per_frame, predict
        self.with_codes = "codes" in predict
        self.with_next = "video" in predict
        self.prefix_len = self.n + 2  # <im_start> x_t <im_end>
        kinds = [SPECIAL] + [FRAME] * self.n + [SPECIAL]
        if self.with_codes:
            kinds += [SPECIAL] + [CODE] * H + [SPECIAL]
        if self.with_next:
            kinds += [SPECIAL] + [FRAME] * self.n + [SPECIAL]
        self.kinds = torch.tensor(kinds, device="cpu")
        self.seq_len = len(kinds)

    def build(self, tokens: torch.Tensor, codes: torch.Tensor | None = None) -> torch.Tensor:
        """``tokens`` [B, >=2, h, w] frame token ids of the clip (x_t, x_{t+1}, ...), ``codes``
        [B, H] code ids -> sequence ids [B, seq_len]."""
        b, v = tokens.shape[0], self.vocab
        pieces: list = [IM_START, tokens[:, 0] + v.frame_offset, IM_END]
        if self.with_codes:
            if codes is None:
                raise ValueError(f"predict={self.predict!r} needs codes, got none")
            pieces += [ACT_START, codes + v.code_offset, ACT_END]
        if self.with_next:
            pieces += [IM_START, tokens[:, 1] + v.frame_offset, IM_END]
        return _pieces_to_ids(pieces, b, tokens.device)

    def prefix(self, tokens_xt: torch.Tensor) -> torch.Tensor:
        """The context of one move: ``<im_start> [x_t] <im_end>`` from ``tokens_xt`` [B, h, w]."""
        pieces = [IM_START, tokens_xt + self.vocab.frame_offset, IM_END]
        return _pieces_to_ids(pieces, tokens_xt.shape[0], tokens_xt.device)

    def loss_mask(self) -> torch.Tensor:
        """[seq_len - 1] bool: which next-token targets carry loss (everything after x_t)."""
        target = torch.arange(1, self.seq_len, device="cpu")
        return target >= self.prefix_len

    def template(self) -> list[Slot]:
        """Slots generated after :meth:`prefix`: forced specials, free code and frame positions."""
        return _slots(
            self.vocab, self.kinds[self.prefix_len :], self._forced_ids()[self.prefix_len :]
        )

    def _forced_ids(self) -> list[int | None]:
        ids: list[int | None] = [IM_START] + [None] * self.n + [IM_END]
        if self.with_codes:
            ids += [ACT_START] + [None] * self.H + [ACT_END]
        if self.with_next:
            ids += [IM_START] + [None] * self.n + [IM_END]
        return ids

    def draft(self, tokens_xt: torch.Tensor) -> torch.Tensor:
        """A guess for every template slot [B, len(template)]: the next frame's tokens are guessed
        to be x_t's (``tokens_xt`` [B, h, w]: a move changes a few), other slots -1 (no guess);
        greedy decoding checks it (:func:`videoworld.ar.generate.generate`)."""
        b = tokens_xt.shape[0]
        out = torch.full((b, len(self.template())), -1, dtype=torch.long, device=tokens_xt.device)
        if self.with_next:
            i = self.H + 2 if self.with_codes else 0
            flat = tokens_xt.reshape(b, -1).long() + self.vocab.frame_offset
            out[:, i + 1 : i + 1 + self.n] = flat
        return out

    def split_generated(self, out: torch.Tensor) -> dict[str, torch.Tensor]:
        """Generated ids [B, len(template)] -> ``codes`` [B, H] and ``next_tokens`` [B, n] as
        codebook indices (offsets removed)."""
        res = {}
        i = 0
        if self.with_codes:
            res["codes"] = out[:, 1 : 1 + self.H] - self.vocab.code_offset
            i = self.H + 2
        if self.with_next:
            res["next_tokens"] = out[:, i + 1 : i + 1 + self.n] - self.vocab.frame_offset
        return res


class RobotLayout:
    """Robot sequence builder: K steps of instruction, frame tokens and H latent codes.

    Args:
        vocab: the id ranges.
        H: latent codes per step.
        tokens_per_frame: tokens of one time step's image(s) (e.g. 16 static + 16 gripper).
        steps: K, the history length.
        predict: ``codes+video``, ``codes`` or ``video``.
    """

    def __init__(
        self, vocab: Vocab, H: int, tokens_per_frame: int, steps: int, predict: str
    ) -> None:
        _check_predict(predict)
        self.vocab, self.H, self.n, self.K, self.predict = (
            vocab,
            H,
            tokens_per_frame,
            steps,
            predict,
        )
        self.with_codes = "codes" in predict
        step_kinds = [SPECIAL, SPECIAL] + [FRAME] * self.n + [SPECIAL]
        step_ids: list[int | None] = [INSTR, IM_START] + [None] * self.n + [IM_END]
        if self.with_codes:
            step_kinds += [SPECIAL] + [CODE] * H + [SPECIAL]
            step_ids += [ACT_START] + [None] * H + [ACT_END]
        self.step_len = len(step_kinds)
        self.kinds = torch.tensor(step_kinds * steps, device="cpu")
        self.forced = step_ids * steps
        self.seq_len = self.step_len * steps
        self.prefix_len = self.n + 3  # <instr> <im_start> x_1 <im_end>

    def build(self, tokens: torch.Tensor, codes: torch.Tensor | None = None) -> torch.Tensor:
        """``tokens`` [B, k, n] frame ids, ``codes`` [B, k, H] -> ids [B, k * step_len]
        (k = K in training; generation builds shorter histories)."""
        b, v = tokens.shape[0], self.vocab
        pieces: list = []
        for k in range(tokens.shape[1]):
            pieces += [INSTR, IM_START, tokens[:, k] + v.frame_offset, IM_END]
            if self.with_codes:
                if codes is None:
                    raise ValueError(f"predict={self.predict!r} needs codes, got none")
                pieces += [ACT_START, codes[:, k] + v.code_offset, ACT_END]
        return _pieces_to_ids(pieces, b, tokens.device)

    def loss_mask(self) -> torch.Tensor:
        """[seq_len - 1] bool: targets after the first image, never ``<instr>``, and in
        ``predict: codes`` never frame tokens."""
        target = torch.arange(1, self.seq_len, device="cpu")
        keep = target >= self.prefix_len
        keep &= torch.tensor([i != INSTR for i in self.forced[1:]], device="cpu")
        if self.predict == "codes":
            keep &= self.kinds[1:] != FRAME
        return keep

    def template(self) -> list[Slot]:
        """Slots after a history ending with an image: this step's codes, then the next step's
        ``<instr> <im_start> [frame] <im_end>`` (without codes: just the next image)."""
        start = self.prefix_len
        end = start + self.step_len
        return _slots(self.vocab, self.kinds[start:end], self.forced[start:end])

    def prefix(self, tokens: torch.Tensor, codes: torch.Tensor | None) -> torch.Tensor:
        """History of k steps ending with image k: ``tokens`` [B, k, n], ``codes`` [B, k-1, H]."""
        b, k = tokens.shape[:2]
        if self.with_codes:
            pad = torch.zeros(b, 1, self.H, dtype=torch.long, device=tokens.device)
            codes = (
                torch.cat([codes.long(), pad], dim=1)
                if codes is not None and k > 1
                else pad.expand(b, k, -1)
            )
        ids = self.build(tokens, codes)
        return ids[:, : (k - 1) * self.step_len + self.prefix_len]

    def draft(self, tokens_last: torch.Tensor) -> torch.Tensor:
        """A guess for every template slot [B, len(template)]: the next image's tokens are
        guessed to be the last image's (``tokens_last`` [B, n]: one control step moves the arm a
        little), other slots -1; greedy decoding checks it."""
        b = tokens_last.shape[0]
        out = torch.full((b, len(self.template())), -1, dtype=torch.long, device=tokens_last.device)
        i = self.H + 2 if self.with_codes else 0
        out[:, i + 2 : i + 2 + self.n] = tokens_last.reshape(b, -1).long() + self.vocab.frame_offset
        return out

    def split_generated(self, out: torch.Tensor) -> dict[str, torch.Tensor]:
        """Generated ids -> ``codes`` [B, H] and ``next_tokens`` [B, n] (offsets removed)."""
        res, i = {}, 0
        if self.with_codes:
            res["codes"] = out[:, 1 : 1 + self.H] - self.vocab.code_offset
            i = self.H + 2
        res["next_tokens"] = out[:, i + 2 : i + 2 + self.n] - self.vocab.frame_offset
        return res


def _slots(vocab: Vocab, kinds: torch.Tensor, forced: Sequence[int | None]) -> list[Slot]:
    slots = []
    for kind, fid in zip(kinds.tolist(), forced):
        if fid is not None:
            slots.append(Slot(forced=fid, kind=SPECIAL))
        else:
            lo, hi = vocab.range(kind)
            slots.append(Slot(lo=lo, hi=hi, kind=kind))
    return slots


class WordVocab:
    """Word ids of robot instructions: built from the training instructions (lower-cased words
    seen at least ``min_count`` times), id 0 = padding, id 1 = unknown word. Nothing is
    downloaded; the model embeds the words with a learned ``EmbeddingBag`` (mean)."""

    PAD, UNK = 0, 1

    def __init__(self, words: Sequence[str]) -> None:
        self.words = ["<pad>", "<unk>", *words]
        self.index = {w: i for i, w in enumerate(self.words)}

    def __len__(self) -> int:
        return len(self.words)

    @staticmethod
    def split(text: str) -> list[str]:
        return re.findall(r"[a-z0-9]+", text.lower())

    @classmethod
    def build(cls, instructions: Iterable[str], min_count: int = 1) -> WordVocab:
        counts = Counter(w for text in instructions for w in cls.split(text))
        return cls(sorted(w for w, c in counts.items() if c >= min_count))

    def encode(self, texts: Sequence[str], max_words: int = 16) -> torch.Tensor:
        """Texts -> word ids [B, max_words], padded with 0, unknown words -> 1."""
        out = torch.zeros(len(texts), max_words, dtype=torch.long)
        for row, text in enumerate(texts):
            ids = [self.index.get(w, self.UNK) for w in self.split(text)][:max_words]
            out[row, : len(ids)] = torch.tensor(ids, dtype=torch.long)
        return out
