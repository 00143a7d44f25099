"""Evidence that the LDM's codes carry the coming change (issue 5; paper Sec. 5.5, fig. B.1).

:class:`Evidence` accumulates, over a validation pass, everything ``ldm_evidence.json`` reports:

- reconstruction MSE of the future frames 1..H against the copy-the-first-frame baseline
  (predict every future frame as frame 0), overall and per step h, and their ratio;
- Go: the board read (``board_reader``, :func:`videoworld.go.render.read_board`) off the
  reconstructed frame t+1 against the board read off the true frame t+1, on every clip (and the
  same for every step h); the move of step 1 is carried by z^1 alone;
- per-step code usage: distinct code ids and perplexity of each step h;
- a fig. B.1-style 2-D PCA projection of each step's FSQ code vectors, coloured by move region
  (Go: where the new stone of frame 1 is, read off frames 0 and 1 by the board reader: pixels
  only, no labels) or, without a reader, by the amount of change between frames 0 and H.

No Lightning here: the LightningModule feeds batches and writes the result.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

import numpy as np
import torch
from einops import rearrange
from torch import Tensor

REGION_NAMES = (
    "lower-left",
    "lower",
    "lower-right",
    "left",
    "centre",
    "right",
    "upper-left",
    "upper",
    "upper-right",
    "pass",
    "other",
)


def load_reader(path: str | None) -> Callable[[np.ndarray], Any] | None:
    """``"module:function"`` -> the function (imported only now), or ``None``."""
    if not path:
        return None
    module, _, name = path.partition(":")
    try:
        return getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError) as err:
        raise ImportError(
            f"board_reader {path!r} could not be imported ({err}); set "
            f"model.init_args.board_reader: null to skip the board evidence"
        ) from err


def _grid(board: Any) -> np.ndarray:
    """A board as an integer grid: accepts an array, or an object with ``.grid``."""
    return np.asarray(getattr(board, "grid", board))


def move_region(before: np.ndarray, after: np.ndarray) -> int:
    """Index into :data:`REGION_NAMES` of the stone that appeared between two grids: the 3x3
    block of the board it falls in (row 0 at the bottom), ``pass`` when nothing changed,
    ``other`` when no single new stone explains the change."""
    new = np.argwhere((before == 0) & (after != 0))
    if len(new) == 0:
        return REGION_NAMES.index("pass" if np.array_equal(before, after) else "other")
    if len(new) > 1:
        return REGION_NAMES.index("other")
    (r, c), n = new[0], before.shape[0]
    return int(min(3 * r // n, 2) * 3 + min(3 * c // n, 2))


def to_uint8(frames: Tensor) -> Tensor:
    """Float frames in [-1, 1] -> uint8 (the data's pixel format)."""
    return ((frames.float().clamp(-1, 1) + 1) * 127.5).round().to(torch.uint8)


class Evidence:
    """Accumulates the LDM evidence over batches; :meth:`summary` returns the JSON dict."""

    def __init__(
        self, H: int, num_codes: int, reader: Callable | None, max_points: int = 2000
    ) -> None:
        self.H, self.num_codes, self.reader, self.max_points = H, num_codes, reader, max_points
        self.se = torch.zeros(H, dtype=torch.float64)
        self.se_copy = torch.zeros(H, dtype=torch.float64)
        self.pixels = 0
        self.ids: list[Tensor] = []
        self.vectors: list[Tensor] = []
        self.labels: list[int] = []
        self.board_ok = np.zeros(H + 1, np.int64)  # frame 0 (first frame) and steps 1..H
        self.clips = 0

    def update(self, frames: Tensor, recon: Tensor, ids: Tensor, code_vectors: Tensor) -> None:
        """frames uint8 [B, 1+H, 3, S, S]; recon float [-1, 1] same shape; ids [B, H];
        code_vectors [B, H, len(levels)]."""
        x = frames.float() / 127.5 - 1
        r = recon.float().clamp(-1, 1)
        dims = (0, 2, 3, 4)
        self.se += ((r[:, 1:] - x[:, 1:]) ** 2).sum(dims).double()
        self.se_copy += ((x[:, :1] - x[:, 1:]) ** 2).sum(dims).double()
        self.pixels += x[:, 0].numel()
        self.ids.append(ids.cpu())
        self.clips += len(frames)
        if self.reader is not None:
            true = rearrange(frames, "b t c y x -> b t y x c").cpu().numpy()
            rec = rearrange(to_uint8(recon), "b t c y x -> b t y x c").cpu().numpy()
            for i in range(len(true)):
                grids_true = [_grid(self.reader(f)) for f in true[i]]
                grids_rec = [_grid(self.reader(f)) for f in rec[i]]
                self.board_ok += [np.array_equal(a, b) for a, b in zip(grids_true, grids_rec)]
                if len(self.labels) < self.max_points:
                    self.labels.append(move_region(grids_true[0], grids_true[1]))
        else:
            change = (x[:, -1] - x[:, 0]).abs().mean((1, 2, 3))
            self.labels += change.tolist()[: max(0, self.max_points - len(self.labels))]
        room = self.max_points - sum(len(v) for v in self.vectors)
        if room > 0:
            self.vectors.append(code_vectors[:room].float().cpu())

    def point_labels(self) -> tuple[list[str], str]:
        """Names of the colour classes of the projected points, and what they mean."""
        if self.reader is not None:
            return [
                REGION_NAMES[i] for i in self.labels
            ], "move region of frame 1 (read off pixels)"
        values = np.asarray(self.labels)
        edges = np.quantile(values, [0.25, 0.5, 0.75]) if len(values) else []
        names = ["change q1 (least)", "change q2", "change q3", "change q4 (most)"]
        return [
            names[int(np.searchsorted(edges, v))] for v in values
        ], "quartile of |frame H - frame 0|"

    def summary(self) -> dict[str, Any]:
        if not self.clips:
            raise ValueError("LDM evidence: no validation clip was seen")
        mse = (self.se / self.pixels).tolist()
        copy = (self.se_copy / self.pixels).tolist()
        ids = torch.cat(self.ids)
        usage, perplexity = [], []
        for h in range(self.H):
            counts = torch.bincount(ids[:, h], minlength=self.num_codes).double()
            p = counts[counts > 0] / counts.sum()
            usage.append(int((counts > 0).sum()))
            perplexity.append(float(torch.exp(-(p * p.log()).sum())))
        future, base = (
            float(self.se.sum() / (self.pixels * self.H)),
            float(self.se_copy.sum() / (self.pixels * self.H)),
        )
        out: dict[str, Any] = {
            "clips": self.clips,
            "future_mse": future,
            "copy_first_frame_mse": base,
            "mse_ratio": future / max(base, 1e-12),
            "per_step": {
                "mse": mse,
                "copy_first_frame_mse": copy,
                "ratio": [m / max(c, 1e-12) for m, c in zip(mse, copy)],
            },
            "code_usage": {
                "num_codes": self.num_codes,
                "distinct_per_step": usage,
                "perplexity_per_step": perplexity,
            },
        }
        if self.reader is not None:
            acc = (self.board_ok / self.clips).tolist()
            out["next_board"] = {
                "what": "read_board(reconstructed frame t+1) == read_board(true frame t+1)",
                "accuracy": acc[1],
                "first_frame_accuracy": acc[0],
                "per_step_accuracy": acc[1:],
            }
        return out

    def projection(self) -> tuple[np.ndarray, np.ndarray, list[str]]:
        """Per step h, the PCA projection to 2-D of its code vectors: ``(xy [H, N, 2],
        vectors [H, N, D], labels)``."""
        vec = torch.cat(self.vectors)  # [N, H, D]
        labels, _ = self.point_labels()
        xy = []
        for h in range(vec.shape[1]):
            v = vec[:, h] - vec[:, h].mean(0)
            _, _, basis = torch.linalg.svd(v, full_matrices=False)
            xy.append((v @ basis[:2].T).numpy() if basis.shape[0] >= 2 else np.zeros((len(v), 2)))
        return np.stack(xy), rearrange(vec, "n h d -> h n d").numpy(), labels[: len(vec)]


def plot_projection(
    xy: np.ndarray, labels: list[str], title: str, path: str, seed: int = 0
) -> None:
    """Fig. B.1-style panels, one per step h, points coloured by class (matplotlib, Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    H = xy.shape[0]
    cols = min(H, 5)
    rows = -(-H // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 3.2 * rows + 0.6), squeeze=False)
    classes = sorted(set(labels))
    cmap = plt.get_cmap("tab10" if len(classes) <= 10 else "tab20")
    rng = np.random.default_rng(seed)
    jitter = rng.normal(scale=0.02, size=xy.shape[1:])  # identical codes would hide each other
    for h in range(H):
        ax = axes[h // cols, h % cols]
        span = np.ptp(xy[h], axis=0).max() if len(xy[h]) else 1.0
        pts = xy[h] + jitter * max(span, 1e-6)
        for k, name in enumerate(classes):
            mask = np.array([lab == name for lab in labels])
            ax.scatter(
                pts[mask, 0], pts[mask, 1], s=5, alpha=0.6, color=cmap(k % cmap.N), label=name
            )
        distinct = len(np.unique(xy[h].round(6), axis=0))
        ax.set_title(f"step h={h + 1} ({distinct} distinct)")
        ax.set_xticks([])
        ax.set_yticks([])
    for k in range(H, rows * cols):
        axes[k // cols, k % cols].axis("off")
    handles, names = axes[0, 0].get_legend_handles_labels()
    fig.legend(
        handles, names, loc="lower center", ncol=min(len(names), 6), fontsize=8, markerscale=3
    )
    fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.08, 1, 0.95))
    fig.savefig(path, dpi=100)
    plt.close(fig)
