"""SGF import (videoworld.go.sgf_io, data_recipes.go_import): folders, zip and tar archives,
other board sizes skipped with a count, malformed files reported and never fatal."""

from __future__ import annotations

import io
import json
import tarfile
import zipfile

from data_recipes import go_import
from videoworld.go.sgf_io import GameRecord, load_games, to_sgf

GOOD = b"(;GM[1]FF[4]SZ[9]KM[7.5]RE[B+2.5];B[ee];W[cc];B[gc];W[tt];B[])"
BIG = b"(;GM[1]FF[4]SZ[19]KM[6.5];B[pd];W[dd])"
BROKEN = b"(;GM[1]FF[4]SZ[9];B[ee];W[c"
ILLEGAL = b"(;GM[1]FF[4]SZ[9];B[ee];W[ee])"
BAD_PROP = b"(;GM[1]FF[4]SZ[9];B[zz])"


def _zip(path, files):
    with zipfile.ZipFile(path, "w") as zf:
        for name, data in files.items():
            zf.writestr(name, data)
    return path


def test_zip_with_malformed_and_19x19(tmp_path):
    src = _zip(
        tmp_path / "games.zip",
        {
            "a/good.sgf": GOOD,
            "big.sgf": BIG,
            "broken.sgf": BROKEN,
            "illegal.sgf": ILLEGAL,
            "badprop.sgf": BAD_PROP,
            "readme.txt": b"not a game",
        },
    )
    games, report = load_games(src)
    assert [g.source for g in games] == ["a/good.sgf"]
    g = games[0]
    assert g.moves == [("b", (4, 4)), ("w", (6, 2)), ("b", (6, 6)), ("w", None), ("b", None)]
    assert g.komi == 7.5 and g.result == "B+2.5" and g.winner == "b" and g.game_id == 0
    d = report.as_dict()
    assert (
        d["imported"] == 1 and d["skipped_other_sizes"] == 1 and d["skipped_by_size"] == {"19": 1}
    )
    reasons = {m["file"]: m["reason"] for m in d["malformed"]}
    assert set(reasons) == {"broken.sgf", "illegal.sgf", "badprop.sgf"}
    assert "illegal" in reasons["illegal.sgf"] and "move 2" in reasons["illegal.sgf"]


def test_tar_and_folder_and_import_recipe(tmp_path):
    tar = tmp_path / "games.tar.gz"
    with tarfile.open(tar, "w:gz") as tf:
        for name, data in {"x.sgf": GOOD, "y.sgf": BROKEN}.items():
            info = tarfile.TarInfo(name)
            info.size = len(data)
            tf.addfile(info, io.BytesIO(data))
    games, report = load_games(tar)
    assert len(games) == 1 and len(report.malformed) == 1
    out = tmp_path / "out"
    res = go_import.main(["--source", str(tar), "--out", str(out)])
    assert res["imported"] == 1 and (out / "game_000000.sgf").is_file()
    go_import.main(["--source", str(tar), "--out", str(out)])  # ids continue after existing
    assert json.loads((out / "import_report.json").read_text())["ids"] == {"000001": "x.sgf"}
    again, _ = load_games(out)
    assert [r.game_id for r in again] == [0, 1] and again[0].moves == games[0].moves


def test_numbered_names_keep_their_ids_and_round_trip(tmp_path):
    rec = GameRecord([("b", (2, 2)), ("w", (6, 6))], result="W+R", random_opening=1)
    (tmp_path / "game_000007.sgf").write_bytes(to_sgf(rec))
    (tmp_path / "zzz.sgf").write_bytes(GOOD)
    games, _ = load_games(tmp_path)
    assert [(g.source, g.game_id) for g in games] == [("game_000007.sgf", 7), ("zzz.sgf", 8)]
    assert games[0].moves == rec.moves and games[0].result == "W+R"
    assert games[0].random_opening == 1 and games[1].random_opening == 0
