"""``videoworld data shard-info DIR``: print a split's manifest and the members of its first sample."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from webdataset.tariterators import tarfile_samples

from videoworld.data.shards import decode_member, list_shards, read_manifest


def main(argv: list[str] | None = None, prog: str = "videoworld data shard-info") -> int:
    parser = argparse.ArgumentParser(prog=prog, description=__doc__)
    parser.add_argument("split_dir", type=Path, help="a split folder, e.g. data/go/frames/train")
    args = parser.parse_args(argv)
    manifest = read_manifest(args.split_dir)
    print(json.dumps({k: v for k, v in manifest.items() if k != "shard_counts"}, indent=1))
    shards = list_shards(args.split_dir)
    if shards:
        sample = next(iter(tarfile_samples([{"url": str(shards[0])}])))
        print(f"first sample {sample['__key__']!r} in {shards[0].name}:")
        for name, data in sample.items():
            if name.startswith("__"):
                continue
            value = decode_member(name, data)
            desc = (
                f"{value.dtype} {list(value.shape)}"
                if hasattr(value, "shape")
                else repr(value)[:120]
            )
            print(f"  {name}: {desc}")
    return 0
