"""Data of the LDM stage (supplement Alg. 1): clips of 1+H frames from ``frames.png``, nothing else.

The LDM is label-free: it reads only the tiled ``frames.png`` of the frames dataset
(``data/<domain>/frames/<split>/``) and yields ``{"frames": uint8 [B, 1+H, 3, S, S]}`` plus the
``__key__`` / ``__shard__`` / ``__index__`` fields the export writer needs. The clip length is the
data recipe's ``H`` (the manifest field); :meth:`LDMData.check_clip` says clearly when a config's
H differs from it.
"""

from __future__ import annotations

from typing import ClassVar

from videoworld.data.datamodule import ShardDataModule


class LDMData(ShardDataModule):
    """Frames-only, label-free shard reader for the LDM (``frames.png`` -> uint8 clips)."""

    sources: ClassVar[dict[str, tuple[str, ...]]] = {"frames": ("frames.png",)}
    label_free: ClassVar[bool] = True

    def recipe_H(self, split: str | None = None) -> int:
        """The clip's H as recorded by the data recipe in the split's ``manifest.json``."""
        split = split or self.hparams.train_split
        manifest = self.manifest(split)
        if "H" not in manifest:
            raise KeyError(
                f"{self.split_dir('frames', split)}/manifest.json has no field 'H' (frames after "
                f"the first in a clip): re-run '{self.make_target}'"
            )
        return int(manifest["H"])

    def check_clip(self, H: int, image_size: int, split: str | None = None) -> None:
        """Raise ``ValueError`` when the shards' H or image size differ from the model's."""
        split = split or self.hparams.train_split
        manifest = self.manifest(split)
        data_H = self.recipe_H(split)
        where = self.split_dir("frames", split)
        if data_H != H:
            raise ValueError(
                f"LDM is configured with H={H} but the clips in {where} have H={data_H} "
                f"(1+{data_H} frames): set model.init_args.H: {data_H}, or re-make the "
                f"data with H={H}"
            )
        size = manifest.get("image_size")
        if size is not None and int(size) != image_size:
            raise ValueError(
                f"LDM is configured with image_size={image_size} but the frames in {where} "
                f"are {size} px: set model.init_args.image_size: {size}"
            )
