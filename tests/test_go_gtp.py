"""GTP client (videoworld.go.gtp): '?' errors, timeouts, restart of a dead engine, the missing
binary message, and GNU Go's all_move_values framing quirk (paper Sec. 4.1: oracle/opponents)."""

from __future__ import annotations

import sys
import textwrap

import pytest

from videoworld.go import gtp
from videoworld.go.gtp import EngineNotFound, GTPEngine, GTPError, GTPTimeout, find_binary

FAKE = textwrap.dedent("""
    import sys, time
    for line in sys.stdin:
        words = line.split()
        if not words:
            continue
        cid, cmd = (words[0], words[1:]) if words[0].isdigit() else ("", words)
        name = cmd[0] if cmd else ""
        if name == "hang":
            time.sleep(60)
        if name == "die":
            sys.exit(1)
        if name == "quit":
            print(f"={cid}\\n", flush=True)
            break
        if name == "fail":
            print(f"?{cid} no such thing\\n", flush=True)
        elif name == "multi":
            print(f"={cid} a\\nb\\nc\\n", flush=True)
        elif name == "short":  # reply without the blank line that ends it
            print(f"={cid} half", flush=True)
        else:
            print(f"={cid} ok {' '.join(cmd)}\\n", flush=True)
""")


@pytest.fixture
def fake(tmp_path):
    script = tmp_path / "fake_engine.py"
    script.write_text(FAKE)
    eng = GTPEngine(f"{sys.executable} {script}", timeout=2.0)
    yield eng
    eng.close()


def test_ok_error_and_multiline_replies(fake):
    assert fake.send("name") == "ok name"
    assert fake.send("multi") == "a\nb\nc"
    with pytest.raises(GTPError, match="no such thing"):
        fake.send("fail")
    assert fake.send("name") == "ok name"  # still in step after an error


def test_timeout_then_stale_reply_is_ignored(fake):
    fake.send("name")
    with pytest.raises(GTPTimeout, match="hang"):
        fake.send("hang", timeout=0.3)
    assert not fake.alive  # the hung process was stopped; the next command restarts it
    assert fake.send("name") == "ok name" and fake.restarts == 1


def test_unterminated_reply_does_not_shift_the_next(fake, monkeypatch):
    monkeypatch.setattr(gtp, "UNTERMINATED", ("short",))
    assert fake.send("short") == "half"
    assert fake.send("name") == "ok name"


def test_restart_replays_the_game(fake):
    fake.send("boardsize 9")
    fake.send("play b E5")
    fake.proc.kill()
    fake.proc.wait()
    assert fake.send("name") == "ok name" and fake.restarts == 1
    assert fake._moves == [("b", "E5")]
    with pytest.raises(GTPError, match="died"):
        fake.send("die")


def test_missing_binary_says_how_to_install(monkeypatch):
    monkeypatch.setenv("PATH", "")
    monkeypatch.setattr(gtp, "FALLBACK_DIRS", ())
    with pytest.raises(EngineNotFound, match="apt-get install -y gnugo"):
        GTPEngine("gnugo --mode gtp").send("name")
    with pytest.raises(FileNotFoundError, match="no-such-engine"):
        find_binary("no-such-engine")


@pytest.fixture
def gnugo() -> str:
    try:
        return find_binary("gnugo")
    except EngineNotFound as err:
        pytest.fail(f"{err} (the Go suite needs GNU Go; CI installs it with 'make setup')")


@pytest.mark.gnugo
def test_gnugo_quirk_errors_and_restart(gnugo):
    with GTPEngine(f"{gnugo} --mode gtp --level 1 --seed 1", timeout=20) as eng:
        eng.setup(9, 7.5)
        eng.play("b", "E5")
        assert eng.send("all_move_values") == ""  # no genmove yet: GNU Go's unterminated reply
        assert eng.send("name") == "GNU Go"
        with pytest.raises(GTPError, match="illegal move"):
            eng.play("w", "E5")
        move = eng.genmove("w")
        assert eng.send("all_move_values").count("\n") > 10
        eng.proc.kill()
        eng.proc.wait()
        stones = eng.send("list_stones white").upper()
        assert stones == move.upper() and eng.send("list_stones black").upper() == "E5"
