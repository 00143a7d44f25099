"""A GTP client for external Go engines (paper Sec. 4.1: the Go oracle and opponents).

One class, :class:`GTPEngine`, drives any engine that speaks the Go Text Protocol as a
subprocess: GNU Go for self-play data and oracle labels here, KataGo or another engine for the
evaluation opponents later, by changing one command-line string, e.g.
``"katago gtp -model m.bin.gz -config gtp.cfg"``.

Every reply is read with a timeout; ``=`` replies return their text, ``?`` replies raise
:class:`GTPError` with the engine's message. Commands carry ids, so a late or stray reply is never
taken for the answer to another command; GNU Go's ``all_move_values`` (which, without a prior
``genmove``, ends its reply without the blank line) is followed by a sync command. A dead engine
is restarted and the game so far (board size, komi, moves) is replayed.
"""

from __future__ import annotations

import os
import queue
import re
import shlex
import shutil
import subprocess
import threading
import time
from pathlib import Path

DEFAULT_GNUGO = "gnugo --mode gtp --level {level} --seed {seed}"
INSTALL_HINT = "install it with 'apt-get install -y gnugo' (or 'make setup')"
FALLBACK_DIRS = ("/usr/games",)
UNTERMINATED = ("all_move_values",)  # GNU Go may omit the blank line that ends these replies
_HEADER = re.compile(r"^([=?])(\d*)(?:\s|$)")


class GTPError(RuntimeError):
    """The engine answered ``?`` (the message is the engine's), or it misbehaved."""


class GTPTimeout(GTPError):
    """No complete reply within the timeout."""


class EngineNotFound(GTPError, FileNotFoundError):
    """The engine binary is neither a path nor on PATH nor in /usr/games."""


def find_binary(name: str) -> str:
    """Resolve an engine binary: an existing path, then PATH, then ``/usr/games``."""
    if os.sep in name and Path(name).is_file():
        return name
    found = shutil.which(name)
    if found:
        return found
    for d in FALLBACK_DIRS:
        cand = Path(d) / name
        if cand.is_file() and os.access(cand, os.X_OK):
            return str(cand)
    hint = INSTALL_HINT if Path(name).name == "gnugo" else "install it or give its full path"
    raise EngineNotFound(
        f"GTP engine binary {name!r} not found on PATH or in {', '.join(FALLBACK_DIRS)}: {hint}"
    )


def gnugo_command(level: int = 10, seed: int = 0, template: str = DEFAULT_GNUGO) -> str:
    """The engine command line for GNU Go at ``level`` with random ``seed``."""
    return template.format(level=level, seed=seed)


class GTPEngine:
    """A GTP engine subprocess with timeouts, error replies as exceptions and restart.

    ``command`` is one shell-style string (``{level}`` / ``{seed}`` placeholders are filled from
    the arguments of the same names). ``timeout`` bounds each reply in seconds. The engine is
    started lazily on the first command; use it as a context manager or call :meth:`close`.
    """

    def __init__(
        self,
        command: str = DEFAULT_GNUGO,
        level: int = 10,
        seed: int = 0,
        timeout: float = 60.0,
        max_restarts: int = 3,
    ) -> None:
        self.command = command.format(level=level, seed=seed)
        self.argv = shlex.split(self.command)
        if not self.argv:
            raise ValueError("empty GTP engine command: give e.g. 'gnugo --mode gtp'")
        self.timeout = timeout
        self.max_restarts = max_restarts
        self.restarts = 0
        self.proc: subprocess.Popen | None = None
        self._started = False
        self._lines: queue.Queue[str | None] = queue.Queue()
        self._pending: list[str] = []
        self._next_id = 1
        self._setup: dict[str, str] = {}  # boardsize / komi / level, replayed on restart
        self._moves: list[tuple[str, str]] = []  # (colour, vertex) played so far

    # ------------------------------------------------------------------ process
    def start(self) -> None:
        """Start the engine process (raises :class:`EngineNotFound` if the binary is missing)."""
        binary = find_binary(self.argv[0])
        self.proc = subprocess.Popen(
            [binary, *self.argv[1:]],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
            bufsize=1,
        )
        self._started = True
        self._lines = queue.Queue()
        self._pending = []
        threading.Thread(target=self._pump, args=(self.proc, self._lines), daemon=True).start()

    @staticmethod
    def _pump(proc: subprocess.Popen, lines: queue.Queue) -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.put(line.rstrip("\r\n"))
        lines.put(None)  # end of stream: the engine died or quit

    @property
    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def restart(self) -> None:
        """Kill the engine if running, start it again, replay board size, komi, level and moves."""
        self._kill()
        self.start()
        for cmd, arg in self._setup.items():
            self._raw(f"{cmd} {arg}")
        self._raw("clear_board")
        for colour, vertex in self._moves:
            self._raw(f"play {colour} {vertex}")

    def _kill(self) -> None:
        if self.proc is not None:
            if self.proc.poll() is None:
                self.proc.kill()
            self.proc.wait()
            self.proc = None

    def close(self) -> None:
        """Send ``quit`` (if alive) and stop the process."""
        if self.alive:
            try:
                self._raw("quit", timeout=5.0)
            except GTPError:
                pass
        self._kill()

    def __enter__(self) -> GTPEngine:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self._kill()
        except Exception:
            pass

    # ------------------------------------------------------------------ protocol
    def send(self, command: str, timeout: float | None = None) -> str:
        """Send one GTP command and return the reply text (without ``=``).

        Raises :class:`GTPError` on a ``?`` reply, :class:`GTPTimeout` when no reply came in
        ``timeout`` seconds (default: the engine's; the engine is then stopped and the next
        command restarts it). Restarts a dead engine, replays the game, and retries.
        """
        while True:
            if not self.alive:
                if self._started:
                    self._restart_or_fail(command)
                else:
                    self.start()
            try:
                reply = self._raw(command, timeout)
                break
            except (BrokenPipeError, EOFError):
                continue
            except GTPTimeout:
                self._kill()  # a busy engine would answer late: the next command restarts it
                raise
        self._track(command, reply)
        return reply

    def _restart_or_fail(self, command: str) -> None:
        if self.restarts >= self.max_restarts:
            raise GTPError(
                f"engine {self.command!r} died {self.restarts} times (last command {command!r}); "
                "check that it runs on its own from a shell"
            )
        self.restarts += 1
        self.restart()

    def _track(self, command: str, reply: str) -> None:
        words = command.split()
        name = words[0] if words else ""
        if name in ("boardsize", "komi", "level") and len(words) > 1:
            self._setup[name] = words[1]
            if name == "boardsize":
                self._moves = []
        elif name == "clear_board":
            self._moves = []
        elif name == "play" and len(words) >= 3:
            self._moves.append((words[1], words[2]))
        elif name == "genmove" and len(words) >= 2 and reply.lower() != "resign":
            self._moves.append((words[1], reply))
        elif name == "undo" and self._moves:
            self._moves.pop()

    def _raw(self, command: str, timeout: float | None = None) -> str:
        if self.proc is None or self.proc.stdin is None:
            raise EOFError("engine not running")
        cid = self._next_id
        self._next_id += 2
        text = f"{cid} {command.strip()}\n"
        name = command.split()[0] if command.split() else ""
        if name in UNTERMINATED:
            text += f"{cid + 1} protocol_version\n"  # its reply header terminates the quirky one
        try:
            self.proc.stdin.write(text)
            self.proc.stdin.flush()
        except (BrokenPipeError, OSError) as err:
            raise BrokenPipeError(f"engine pipe closed: {err}") from err
        ok, body = self._read_reply(cid, timeout if timeout is not None else self.timeout, command)
        if name in UNTERMINATED:
            self._read_reply(cid + 1, self.timeout, "protocol_version")
        if not ok:
            raise GTPError(f"engine refused {command!r}: {body}")
        return body

    def _next_line(self, deadline: float, command: str) -> str:
        if self._pending:
            return self._pending.pop(0)
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            raise GTPTimeout(f"no reply to {command!r} from {self.command!r} in time")
        try:
            line = self._lines.get(timeout=remaining)
        except queue.Empty:
            raise GTPTimeout(
                f"no reply to {command!r} from {self.command!r} within the timeout; "
                "raise the timeout or lower the engine level"
            ) from None
        if line is None:
            self._lines.put(None)
            raise EOFError(f"engine {self.command!r} exited while answering {command!r}")
        return line

    def _read_reply(self, cid: int, timeout: float, command: str) -> tuple[bool, str]:
        deadline = time.monotonic() + timeout
        while True:  # skip stray lines and stale replies until our header
            line = self._next_line(deadline, command)
            m = _HEADER.match(line)
            if m and m.group(2) == str(cid):
                break
        ok = m.group(1) == "="
        body = [line[m.end() :]]
        while True:
            line = self._next_line(deadline, command)
            if line.strip() == "":
                break
            if _HEADER.match(line):  # next reply began: this one was unterminated
                self._pending.insert(0, line)
                break
            body.append(line)
        return ok, "\n".join(body).strip()

    # ------------------------------------------------------------------ helpers
    def setup(self, size: int = 9, komi: float = 7.5) -> None:
        """``boardsize``, ``komi`` and ``clear_board``."""
        self.send(f"boardsize {size}")
        self.send(f"komi {komi:g}")
        self.send("clear_board")

    def play(self, colour: str, vertex: str) -> None:
        self.send(f"play {colour} {vertex}")

    def genmove(self, colour: str) -> str:
        """Ask the engine to choose and play a move; returns the vertex, ``pass`` or ``resign``."""
        return self.send(f"genmove {colour}")
