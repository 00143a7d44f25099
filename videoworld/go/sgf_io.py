"""SGF game records in and out (paper Sec. 3 / supplement C: the games behind Video-GoBench).

:func:`iter_sgf_files` reads SGF files from a folder, a ``.zip`` or a ``.tar`` (any compression);
:func:`load_games` parses them into :class:`GameRecord` (moves checked by our rules), keeping only
one board size (9x9 by default) and never raising on a bad file: sizes skipped are counted and
malformed files are listed with their name and the reason in an :class:`ImportReport`.
"""

from __future__ import annotations

import re
import tarfile
import zipfile
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from sgfmill import sgf

from videoworld.go.board import DEFAULT_KOMI, Board, IllegalMove, Move

_NUMBERED = re.compile(r"game_(\d+)\.sgf$")
_RANDOM_OPENING = re.compile(r"random_opening=(\d+)")


@dataclass
class GameRecord:
    """One game: its moves ``(colour, (row, col) | None)`` from the empty board (or from the root
    setup stones), komi, SGF result string (``"B+3.5"``, ``"W+R"``, ``""`` if unknown), source
    name and the game id used in shard keys."""

    moves: list[tuple[str, Move]]
    size: int = 9
    komi: float = DEFAULT_KOMI
    result: str = ""
    source: str = ""
    game_id: int = -1
    setup: list[tuple[str, tuple[int, int]]] = field(default_factory=list)
    random_opening: int = 0  # leading random moves (self-play diversity), from GC[random_opening=N]

    def boards(self) -> list[Board]:
        """The board after each ply: ``[initial, after move 1, ..., after the last move]``."""
        board = self.initial_board()
        out = [board.copy()]
        for colour, move in self.moves:
            board.play(move, colour)
            out.append(board.copy())
        return out

    def initial_board(self) -> Board:
        board = Board(self.size, komi=self.komi)
        for colour, point in self.setup:
            board.grid[point] = 1 if colour == "b" else 2
        if self.moves:
            board.to_move = self.moves[0][0]
        return board

    @property
    def winner(self) -> str | None:
        """``"b"``, ``"w"`` or ``None`` (draw, void or unknown)."""
        r = self.result.strip().upper()[:2]
        return {"B+": "b", "W+": "w"}.get(r)


@dataclass
class ImportReport:
    """What :func:`load_games` kept and skipped."""

    imported: int = 0
    skipped_size: Counter = field(default_factory=Counter)
    malformed: list[dict] = field(default_factory=list)

    def as_dict(self) -> dict:
        return {
            "imported": self.imported,
            "skipped_other_sizes": sum(self.skipped_size.values()),
            "skipped_by_size": {str(k): v for k, v in sorted(self.skipped_size.items())},
            "malformed": self.malformed,
        }


def iter_sgf_files(source: Path | str) -> Iterator[tuple[str, bytes]]:
    """``(name, bytes)`` of every ``.sgf`` in a folder (recursive), ``.zip`` or ``.tar[.gz|...]``,
    sorted by name."""
    source = Path(source)
    if source.is_dir():
        for path in sorted(source.rglob("*.sgf")):
            yield str(path.relative_to(source)), path.read_bytes()
    elif source.is_file() and zipfile.is_zipfile(source):
        with zipfile.ZipFile(source) as zf:
            for name in sorted(zf.namelist()):
                if name.lower().endswith(".sgf"):
                    yield name, zf.read(name)
    elif source.is_file() and tarfile.is_tarfile(source):
        with tarfile.open(source) as tf:
            members = sorted((m for m in tf.getmembers() if m.isfile()), key=lambda m: m.name)
            for m in members:
                if m.name.lower().endswith(".sgf"):
                    f = tf.extractfile(m)
                    if f is not None:
                        yield m.name, f.read()
    elif source.is_file() and source.suffix.lower() == ".sgf":
        yield source.name, source.read_bytes()
    else:
        raise FileNotFoundError(
            f"SGF source {source} is not a folder, .zip, .tar or .sgf file: give one of those "
            "(the shipped games are in data_recipes/go/games)"
        )


def parse_game(data: bytes, name: str = "", size: int | None = 9) -> GameRecord | int:
    """Parse one SGF; returns the record, or the board size when it differs from ``size``.

    Raises ``ValueError`` with a reason when the file is malformed or a move is illegal.
    """
    try:
        game = sgf.Sgf_game.from_bytes(data)
    except ValueError as err:
        raise ValueError(f"not valid SGF: {err}") from err
    if size is not None and game.get_size() != size:
        return game.get_size()
    root = game.get_root()
    try:
        komi = float(game.get_komi())
    except ValueError:
        komi = DEFAULT_KOMI
    result = root.get("RE") if root.has_property("RE") else ""
    setup: list[tuple[str, tuple[int, int]]] = []
    blacks, whites, empties = root.get_setup_stones()
    setup += [("b", p) for p in sorted(blacks)] + [("w", p) for p in sorted(whites)]
    moves: list[tuple[str, Move]] = []
    try:
        for node in game.get_main_sequence()[1:]:
            colour, move = node.get_move()
            if colour is not None:
                moves.append((colour, move))
    except ValueError as err:
        raise ValueError(f"bad move property: {err}") from err
    comment = root.get("GC") if root.has_property("GC") else ""
    found = _RANDOM_OPENING.search(str(comment))
    record = GameRecord(
        moves,
        game.get_size(),
        komi,
        str(result),
        name,
        setup=setup,
        random_opening=int(found.group(1)) if found else 0,
    )
    board = record.initial_board()
    for i, (colour, move) in enumerate(moves):
        try:
            board.play(move, colour)
        except IllegalMove as err:
            raise ValueError(f"move {i + 1} ({colour.upper()} {move}) is illegal: {err}") from err
    return record


def assign_ids(names: list[str]) -> dict[str, int]:
    """Game ids: the number of ``game_NNNNNN.sgf`` names, then the others after the largest
    number, in sorted order (stable across runs for the same set of files)."""
    ids: dict[str, int] = {}
    for n in names:
        m = _NUMBERED.search(n)
        if m:
            ids[n] = int(m.group(1))
    nxt = max(ids.values(), default=-1) + 1
    for n in sorted(names):
        if n not in ids:
            ids[n] = nxt
            nxt += 1
    return ids


def load_games(source: Path | str, size: int = 9) -> tuple[list[GameRecord], ImportReport]:
    """Load every ``size`` x ``size`` game of ``source``; never raises on a bad file."""
    report = ImportReport()
    records: list[GameRecord] = []
    for name, data in iter_sgf_files(source):
        try:
            rec = parse_game(data, name, size)
        except Exception as err:  # one bad file must never stop the import
            report.malformed.append({"file": name, "reason": str(err) or type(err).__name__})
            continue
        if isinstance(rec, int):
            report.skipped_size[rec] += 1
            continue
        records.append(rec)
    ids = assign_ids([r.source for r in records])
    for r in records:
        r.game_id = ids[r.source]
    records.sort(key=lambda r: r.game_id)
    report.imported = len(records)
    return records, report


def to_sgf(record: GameRecord) -> bytes:
    """Compact SGF (no line wrapping) of a record."""
    game = sgf.Sgf_game(size=record.size)
    root = game.get_root()
    root.set("KM", record.komi)
    if record.result:
        root.set("RE", record.result)
    if record.random_opening:
        root.set("GC", f"random_opening={record.random_opening}")
    if record.setup:
        root.set_setup_stones(
            {p for c, p in record.setup if c == "b"}, {p for c, p in record.setup if c == "w"}
        )
    for colour, move in record.moves:
        game.extend_main_sequence().set_move(colour, move)
    return game.serialise(wrap=None)
