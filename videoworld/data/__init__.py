"""The shard layer every stage uses: atomic, resumable WebDataset writing and one reading base."""

from videoworld.data.shards import (
    ShardSetWriter,
    decode_member,
    encode_member,
    list_shards,
    read_manifest,
    write_shard,
)

__all__ = [
    "ShardSetWriter",
    "decode_member",
    "encode_member",
    "list_shards",
    "read_manifest",
    "write_shard",
]
