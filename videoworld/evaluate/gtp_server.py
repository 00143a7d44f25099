"""``videoworld gtp``: the agent as a GTP v2 engine on stdin/stdout (paper Sec. 5.1 matches).

Any GTP controller (GNU Go's ``--gtp-connect``, Sabaki, GoGui, our arena) can drive it. Logs go
to stderr only. Every command answers ``= ...`` or ``? message``; malformed input never ends the
engine, only ``quit`` (or end of input) does. Our :class:`Board` holds the game and judges every
move; ``genmove`` asks the player (by default the VideoWorld agent built from the main job's
checkpoints under ``runs/go/``) and plays its answer only if legal. The player itself retries
illegal proposals (and, with ``resample_pass``, proposed passes) with its next candidates
(config ``max_retries``) and passes when they run out; the engine counts first-try illegal
proposals and reports them on stderr and by the ``videoworld-stats`` extension command.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from typing import IO

from videoworld import __version__
from videoworld.evaluate.players import Player, from_vertex, make_player, to_vertex
from videoworld.go.board import Board, IllegalMove

COMMANDS = (
    "protocol_version",
    "name",
    "version",
    "known_command",
    "list_commands",
    "boardsize",
    "clear_board",
    "komi",
    "play",
    "genmove",
    "reg_genmove",
    "undo",
    "showboard",
    "final_score",
    "quit",
    "videoworld-stats",
)


class GTPSyntaxError(ValueError):
    pass


def parse_colour(word: str) -> str:
    w = word.lower()
    if w in ("b", "black"):
        return "b"
    if w in ("w", "white"):
        return "w"
    raise GTPSyntaxError(f"invalid color {word!r}")


class GTPServer:
    """Dispatches GTP commands to a :class:`Board` and a :class:`Player`."""

    def __init__(
        self,
        player: Player,
        size: int = 9,
        komi: float = 7.5,
        log: Callable[[str], None] | None = None,
    ) -> None:
        self.player = player
        self.size, self.komi = size, komi
        self.board = Board(size, komi=komi)
        self.log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
        self.genmoves = 0
        self.illegal_first_try = 0
        self.player.reset(size, komi)

    # ------------------------------------------------------------------ dispatch
    def handle(self, line: str) -> tuple[str, bool]:
        """Answer one input line; returns (reply text, quit?). Empty text for blank lines."""
        line = line.split("#", 1)[0].replace("\t", " ").strip()
        if not line:
            return "", False
        words = line.split()
        cid = ""
        if words[0].isdigit():
            cid, words = words[0], words[1:]
            if not words:
                return f"?{cid} empty command\n\n", False
        name, args = words[0].lower(), words[1:]
        if name not in COMMANDS:
            return f"?{cid} unknown command\n\n", False
        try:
            body = getattr(self, "cmd_" + name.replace("-", "_"))(args)
        except (GTPSyntaxError, IllegalMove, ValueError) as err:
            return f"?{cid} {err}\n\n", False
        except Exception as err:  # the engine never dies on a bad command
            self.log(f"error in {name}: {type(err).__name__}: {err}")
            return f"?{cid} internal error: {err}\n\n", False
        return f"={cid} {body}".rstrip() + "\n\n", name == "quit"

    def serve(self, stdin: IO[str], stdout: IO[str]) -> None:
        for line in stdin:
            reply, done = self.handle(line)
            if reply:
                stdout.write(reply)
                stdout.flush()
            if done:
                break

    def _reset(self) -> None:
        self.board = Board(self.size, komi=self.komi)
        self.player.reset(self.size, self.komi)

    # ------------------------------------------------------------------ commands
    def cmd_protocol_version(self, args):
        return "2"

    def cmd_name(self, args):
        return "videoworld"

    def cmd_version(self, args):
        return __version__

    def cmd_known_command(self, args):
        if len(args) != 1:
            raise GTPSyntaxError("known_command takes one argument")
        return "true" if args[0].lower() in COMMANDS else "false"

    def cmd_list_commands(self, args):
        return "\n".join(COMMANDS)

    def cmd_boardsize(self, args):
        if len(args) != 1 or not args[0].isdigit():
            raise GTPSyntaxError("boardsize takes one integer")
        size = int(args[0])
        if size != 9:
            raise GTPSyntaxError(f"unacceptable size {size}: the model was trained on 9x9")
        self.size = size
        self._reset()
        return ""

    def cmd_clear_board(self, args):
        self._reset()
        return ""

    def cmd_komi(self, args):
        try:
            self.komi = float(args[0])
        except (IndexError, ValueError):
            raise GTPSyntaxError("komi takes one number") from None
        self.board.komi = self.komi
        return ""

    def _move_arg(self, args) -> tuple[str, object]:
        if len(args) != 2:
            raise GTPSyntaxError("expected a color and a vertex")
        colour = parse_colour(args[0])
        try:
            move = from_vertex(args[1], self.size)
        except ValueError:
            raise GTPSyntaxError(f"invalid vertex {args[1]!r}") from None
        if move == "resign":
            raise GTPSyntaxError("resign is not a move to play")
        return colour, move

    def cmd_play(self, args):
        colour, move = self._move_arg(args)
        if self.board.is_over:
            self.board.passes = 0  # a controller may play on after two passes
        try:
            self.board.play(move, colour)
        except IllegalMove as err:
            raise IllegalMove(f"illegal move: {err}") from None
        self.player.observe(colour, move)
        return ""

    def _choose(self, colour: str):
        board = self.board.copy()
        board.to_move = colour
        if board.is_over:
            board.passes = 0
        move = self.player.genmove(board)
        self.genmoves += 1
        # players that retry internally report whether their first proposal was illegal
        first_try_illegal = bool(
            (getattr(self.player, "last_stats", None) or {}).get("first_try_illegal")
        )
        if move not in ("resign", None) and not board.is_legal(move):
            self.log(f"player proposed illegal {to_vertex(move)}: passing")
            first_try_illegal, move = True, None
        self.illegal_first_try += first_try_illegal
        return board, move

    def cmd_genmove(self, args):
        if len(args) != 1:
            raise GTPSyntaxError("genmove takes one color")
        colour = parse_colour(args[0])
        _, move = self._choose(colour)
        if move == "resign":
            return "resign"
        if self.board.is_over:
            self.board.passes = 0
        self.board.play(move, colour)
        return to_vertex(move).upper() if move else "pass"

    def cmd_reg_genmove(self, args):
        if len(args) != 1:
            raise GTPSyntaxError("reg_genmove takes one color")
        _, move = self._choose(parse_colour(args[0]))
        return "resign" if move == "resign" else (to_vertex(move).upper() if move else "pass")

    def cmd_undo(self, args):
        if not self.board.moves:
            raise GTPSyntaxError("cannot undo")
        moves = self.board.moves[:-1]
        self._reset()
        for colour, move in moves:
            self.board.play(move, colour)
            self.player.observe(colour, move)
        return ""

    def cmd_showboard(self, args):
        letters = "ABCDEFGHJKLMNOPQRST"[: self.size]
        rows = ["   " + " ".join(letters)]
        for r in range(self.size - 1, -1, -1):
            rows.append(f"{r + 1:2d} " + " ".join(".XO"[int(v)] for v in self.board.grid[r]))
        return "\n" + "\n".join(rows)

    def cmd_final_score(self, args):
        return self.board.result()

    def cmd_quit(self, args):
        return ""

    def cmd_videoworld_stats(self, args):
        return f"genmoves {self.genmoves} illegal_first_try {self.illegal_first_try}"


def build_player(args: argparse.Namespace) -> Player:
    if args.player == "random":
        return make_player({"kind": "random", "seed": args.seed})
    if args.player == "gnugo":
        return make_player({"kind": "gtp", "level": args.level, "seed": args.seed})
    spec = {"kind": "videoworld", "seed": args.seed}
    for key in ("ar_ckpt", "idm_ckpt", "tokenizer_ckpt", "config"):
        if getattr(args, key, None):
            spec[key] = str(getattr(args, key))
    return make_player(spec)


def main(argv: list[str] | None = None, prog: str = "videoworld gtp") -> int:
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--player",
        choices=("videoworld", "random", "gnugo"),
        default="videoworld",
        help="who chooses the moves (default: the trained VideoWorld agent)",
    )
    parser.add_argument(
        "--config",
        default=None,
        help="eval config naming the checkpoints (default configs/eval.yaml)",
    )
    parser.add_argument("--ar-ckpt", dest="ar_ckpt", default=None, help="AR checkpoint")
    parser.add_argument("--idm-ckpt", dest="idm_ckpt", default=None, help="IDM checkpoint")
    parser.add_argument(
        "--tokenizer-ckpt",
        dest="tokenizer_ckpt",
        default=None,
        help="the AR's tokenizer (default: the config's with its AR, else the AR's own)",
    )
    parser.add_argument("--level", type=int, default=1, help="GNU Go level for --player gnugo")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    server = GTPServer(build_player(args))
    server.log(f"videoworld {__version__} GTP engine ready (player: {args.player})")
    server.serve(sys.stdin, sys.stdout)
    server.log(f"stats: {server.cmd_videoworld_stats([])}")
    return 0
