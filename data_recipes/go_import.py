"""Import SGF game records into a Video-GoBench games folder (paper Sec. 3: human and engine
games behind Video-GoBench).

Reads a folder, ``.zip`` or ``.tar`` of SGF files, keeps the 9x9 games whose moves are legal by
our rules (:mod:`videoworld.go.board`), and writes each as a compact ``game_NNNNNN.sgf`` into
``--out`` (ids continue after the largest id already there), with ``import_report.json``:
counts, the sizes skipped, every malformed file with the reason, and the id -> source mapping.
A bad file is reported, never fatal. The shard recipe also reads a .zip/.tar directly.

Run: ``python -m data_recipes.go_import --source games.zip --out data/go/imported``
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from videoworld.go.sgf_io import assign_ids, load_games, to_sgf


def import_games(source: Path | str, out: Path | str, size: int = 9) -> dict:
    """Copy the valid ``size`` x ``size`` games of ``source`` into ``out``; returns the report."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    records, report = load_games(source, size)
    existing = assign_ids([p.name for p in out.glob("game_*.sgf")])
    first = max(existing.values(), default=-1) + 1
    mapping = {}
    for i, rec in enumerate(records):
        gid = first + i
        path = out / f"game_{gid:06d}.sgf"
        tmp = path.with_suffix(".sgf.partial")
        tmp.write_bytes(to_sgf(rec))
        os.replace(tmp, path)
        mapping[f"{gid:06d}"] = rec.source
    result = {
        "source": str(source),
        "out": str(out),
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
        **report.as_dict(),
        "ids": mapping,
    }
    (out / "import_report.json").write_text(json.dumps(result, indent=1))
    return result


def main(argv: Sequence[str] | None = None) -> dict:
    """Command line for :func:`import_games` (``videoworld data go-import``)."""
    p = argparse.ArgumentParser(prog="go-import", description=__doc__.split("\n\n")[0])
    p.add_argument("--source", type=Path, required=True, help="SGF folder, .zip or .tar")
    p.add_argument("--out", type=Path, required=True, help="games folder to write into")
    p.add_argument("--size", type=int, default=9, help="board size to keep")
    args = p.parse_args(argv)
    result = import_games(args.source, args.out, args.size)
    print(
        f"imported {result['imported']} games, skipped {result['skipped_other_sizes']} of other "
        f"sizes, {len(result['malformed'])} malformed (see {args.out}/import_report.json)",
        file=sys.stderr,
    )
    return result


if __name__ == "__main__":
    main()
