"""The main job's report: ``runs/<domain>/report.md`` with JSON and PNG plots beside it.

Go: the Table 1 analogue (legal %, Action-Value %, Best-Action Acc %, Elo with its 95% interval,
win rate per opponent) for VideoWorld, the video-only baseline, the random player and the GNU Go
references; the paper's central claim reproduced small (VideoWorld minus video-only in Best-Action
Acc, with its interval) and the CPU default's floors, each said met or not; a strip of generated
next frames beside the real ones; and the paper's numbers with the differences of setting stated.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import torch

PAPER_GO = [  # paper Table 1 (9x9, oracle KataGo-9d, Elo anchored at KataGo-human-9d = 2700)
    ("KataGo-human-1d", "state", 100, 67.6, 64.5, 2019),
    ("KataGo-human-5d", "state", 100, 83.5, 83.7, 2253),
    ("Transformer 300M", "state", 99.8, 79.7, 87.2, 2308),
    ("Transformer 300M", "video", 99.6, 59.7, 58.9, 1998),
    ("VideoWorld 50M", "video", 99.5, 73.9, 80.9, 2093),
    ("VideoWorld 150M", "video", 99.7, 82.0, 86.7, 2218),
    ("VideoWorld 300M", "video", 99.7, 83.7, 88.1, 2317),
]
INPUTS = {"videoworld": "video", "video-only": "video", "random": "state"}


def _fmt(value: Any, digits: int = 1) -> str:
    return "n/a" if value is None else f"{value:.{digits}f}"


def go_table(results: dict) -> list[str]:
    offline = results.get("offline", {})
    elo = results.get("elo", {})
    arena = results.get("arena", {})
    pairs = arena.get("pairs", {})
    legal_play = arena.get("legal_first_try_pct", {})
    names = list(dict.fromkeys([*offline, *elo]))
    opponents = sorted({k.split(" vs ")[1] for k in pairs})
    head = [
        "Agent",
        "Input",
        "Legal % (offline)",
        "Legal % (games)",
        "Action-Value %",
        "Best-Action Acc %",
        "Best-Action Acc, stones %",
        "Best-Action Acc, first proposal %",
        "Game move %",
        "Pass %",
        "Elo (95% CI)",
        *[f"wins vs {o}" for o in opponents],
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name in names:
        off = offline.get(name, {})
        r = elo.get(name)
        elo_s = "n/a" if r is None else f"{r['elo']:.0f} [{r['lo']:.0f}, {r['hi']:.0f}]"
        wins = []
        for o in opponents:
            rec = pairs.get(f"{name} vs {o}")
            wins.append(
                ""
                if rec is None or o == name
                else f"{100 * rec['win_rate']:.0f}% of {rec['games']}"
            )
        row = [
            name,
            INPUTS.get(name, "state"),
            _fmt(off.get("legal_pct")),
            _fmt(legal_play.get(name)),
            _fmt(off.get("action_value_pct")),
            _fmt(off.get("best_action_acc_pct")),
            _fmt(off.get("best_action_stone_pct")),
            _fmt(off.get("best_action_first_pct")),
            _fmt(off.get("game_move_acc_pct")),
            _fmt(off.get("pass_pct")),
            elo_s,
            *wins,
        ]
        lines.append("| " + " | ".join(row) + " |")
    return lines


# the CPU default's floors for the main job: its legal rate, its wins against random-legal, and
# Best-Action Acc above the video-only baseline's (the third needs no number)
LEGAL_FLOOR, WIN_FLOOR = 99.0, 95.0


def _yes(ok: bool) -> str:
    return "met" if ok else "**not met**"


def _p(value: float) -> str:
    return "p < 0.001" if value < 0.001 else f"p = {value:.3f}"


def _pts(value: float) -> str:
    """Signed points to one decimal, or two where one decimal would print a bound that is not
    0 as 0.0 (so ``[+0.01, +1.1]`` does not read as an interval that touches 0)."""
    return f"{value:+.2f}" if value != 0 and round(value, 1) == 0 else f"{value:+.1f}"


def _tests_disagree(claim: dict, excludes: bool) -> str:
    """A sentence where Newcombe's interval and McNemar's exact test tell the claim apart
    differently at the 5% level (they can, with few discordant positions), else ``""``."""
    if excludes == (claim["p_value"] < 0.05):
        return ""
    discordant = claim["a_only"] + claim["b_only"]
    verdict = "does not reject" if excludes else "rejects"
    return (
        f" McNemar's exact test {verdict} equal rates at the 5% level, so with {discordant} "
        "discordant positions the two tests disagree: read the difference as uncertain."
    )


def resigned(arena: dict) -> str:
    """``"2 games ended by resignation (gnugo-l1 resigned 1, ...)"`` from the arena summary: a
    resignation is a loss and counts as the opponent's win, so the report says who resigned."""
    counts = arena.get("resignations", {})
    if not counts:
        return "0 games ended by resignation"
    who = ", ".join(f"{name} resigned {n}" for name, n in sorted(counts.items()))
    total = sum(counts.values())
    return f"{total} game{'s' if total != 1 else ''} ended by resignation ({who})"


def _first_claim(first: dict | None) -> list[str]:
    """The claim on the first proposals (before any retry), beside the chosen moves' one."""
    if not first:
        return []
    return [
        f"On the first proposals (the model's most likely move, pass included, before any retry)"
        f" the difference is {first['diff_pct']:+.1f} points ([{_pts(first['lo_pct'])}, "
        f"{_pts(first['hi_pct'])}], McNemar's exact {_p(first['p_value'])}).",
        "",
    ]


def claim_lines(results: dict) -> list[str]:
    """The paper's central claim, small, and the floors, from ``results`` (``eval.json``)."""
    claim = results.get("claim")
    offline = results.get("offline", {}).get("videoworld", {})
    pairs = results.get("arena", {}).get("pairs", {})
    lines = ["## The central claim and the floors", ""]
    if claim:
        excludes = claim["lo_pct"] > 0 or claim["hi_pct"] < 0
        disagree = _tests_disagree(claim, excludes)
        lines += [
            "VideoWorld minus video-only in Best-Action Acc of the chosen moves: "
            f"**{claim['diff_pct']:+.1f} points** "
            f"(95% interval [{_pts(claim['lo_pct'])}, {_pts(claim['hi_pct'])}] over the "
            f"{claim['positions']} test positions both agents saw; only VideoWorld found the best "
            f"move on {claim['a_only']} of them, only video-only on {claim['b_only']}; McNemar's "
            f"exact {_p(claim['p_value'])}). The interval {'excludes' if excludes else 'includes'}"
            f" 0.{disagree} {'The interval' if disagree else 'It'} covers the test "
            "positions for these checkpoints only: retraining a stage with another seed moves "
            "the figures as well.",
            "",
        ]
        lines += _first_claim(results.get("claim_first"))
    rows = []
    if offline:
        legal = offline["legal_pct"]
        rows.append(
            (
                f"VideoWorld legal first try >= {LEGAL_FLOOR:.0f}% (offline)",
                f"{legal:.1f}%",
                _yes(legal >= LEGAL_FLOOR),
            )
        )
    rec = pairs.get("videoworld vs random")
    if rec:
        rate = 100 * rec["win_rate"]
        rows.append(
            (
                f"VideoWorld wins >= {WIN_FLOOR:.0f}% against random-legal",
                f"{rec['wins']:g} of {rec['games']} ({rate:.0f}%)",
                _yes(rate >= WIN_FLOOR),
            )
        )
    if claim:
        ok = claim["diff_pct"] > 0
        note = "" if not ok or claim["lo_pct"] > 0 else " (the interval includes 0)"
        rows.append(
            (
                "VideoWorld's Best-Action Acc above video-only's",
                f"{claim['diff_pct']:+.1f} points",
                _yes(ok) + note,
            )
        )
    if rows:
        lines += ["| floor (CPU default) | measured | |", "|---|---|---|"]
        lines += [f"| {a} | {b} | {c} |" for a, b, c in rows]
        lines.append("")
    return lines if len(lines) > 2 else []


def _bar_chart(results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    offline = results.get("offline", {})
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.5))
    names = list(offline)
    axes[0].bar(names, [offline[n]["best_action_acc_pct"] for n in names], color="tab:blue")
    axes[0].set_ylabel("Best-Action Acc % (vs GNU Go level 10)")
    axes[0].set_ylim(0, 100)
    elo = results.get("elo", {})
    if elo:
        en = list(elo)
        vals = np.array([elo[n]["elo"] for n in en])
        err = np.array(
            [[elo[n]["elo"] - elo[n]["lo"] for n in en], [elo[n]["hi"] - elo[n]["elo"] for n in en]]
        )
        axes[1].errorbar(en, vals, yerr=err, fmt="o", capsize=4)
        axes[1].set_ylabel("Elo (GNU Go level 10 = anchor)")
        axes[1].tick_params(axis="x", rotation=30)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _strip_png(strip: list[torch.Tensor], path: Path) -> bool:
    if not strip:
        return False
    import cv2

    rows = [np.concatenate([f.permute(1, 2, 0).numpy() for f in part], axis=1) for part in strip]
    image = np.concatenate(rows, axis=0)
    cv2.imwrite(str(path), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    return True


def write_go_report(results: dict, strip: list[torch.Tensor], path: Path) -> Path:
    """Write the markdown report, ``report.json``, ``report_metrics.png``, ``report_strip.png``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    (path.parent / "report.json").write_text(json.dumps(results, indent=1))
    _bar_chart(results, path.parent / "report_metrics.png")
    has_strip = _strip_png(strip, path.parent / "report_strip.png")
    arena = results.get("arena", {})
    lines = [
        "# VideoWorld on 9x9 Go: the main job's report",
        "",
        "Generated by `make eval` (`videoworld test --config configs/eval.yaml`); every number "
        "below was measured by that run (`report.json` holds them all).",
        "",
        "## Table 1 analogue",
        "",
        *go_table(results),
        "",
        f"Arena: {arena.get('games', 0)} games, {arena.get('void', 0)} void, "
        f"{arena.get('forfeits', 0)} forfeits by illegal moves, {resigned(arena)}, "
        f"{arena.get('referee_disagreements', 0)} disagreements between our area score and GNU Go's "
        "`final_score` on the winner. Elo: maximum likelihood over all non-void games, GNU Go "
        "level 10 anchored at 1800 (a documented, reproducible anchor; the paper anchors "
        "KataGo-human-9d at 2700, so absolute values are not comparable).",
        "",
        "Legal % (offline): the share of first proposals (the model's most likely move) that "
        "are legal. Action-Value % and Best-Action Acc %: of the move the agent chooses, as it "
        "would answer `genmove`: after an illegal first proposal, or a pass (resampled like an "
        "illegal move, `resample_pass`), its next candidates, so it passes only when none of "
        "them is a legal stone. Best-Action Acc, first proposal %: the same for the first "
        "proposal, pass included (the figure reports gave before session 39). Best-Action Acc, "
        "stones %: over the test positions whose best move is a stone (the others end a game, "
        "where a pass is best, and an agent that always passes finds it). Game move %: the "
        "share of test positions where the first proposal is the move played in the game (read "
        "off the true next frame), i.e. the IDM's accuracy given the AR's generated frame and "
        "codes. Pass %: the share of first proposals that are a pass (greedy, or the most "
        "likely move pooled over the AR's top move codes with `branch` and over the board's "
        "symmetries with `symmetries`).",
        "",
        "![metrics](report_metrics.png)",
        "",
        *claim_lines(results),
    ]
    if has_strip:
        lines += [
            "## Generated next frames",
            "",
            "Rows: the board x_t, the real x_{t+1}, the frame VideoWorld generated.",
            "",
            "![strip](report_strip.png)",
            "",
        ]
    lines += [
        "## The paper's numbers (Table 1) beside ours",
        "",
        "| Agent (paper) | Input | Legal % | Action-Value % | Best-Action Acc % | Elo |",
        "|---|---|---|---|---|---|",
        *[f"| {a} | {i} | {lg} | {av} | {ba} | {e} |" for a, i, lg, av, ba, e in PAPER_GO],
        "",
        "Differences of setting: the oracle here is GNU Go 3.8 level 10 (the paper's is KataGo-9d), "
        "Action-Value uses GNU Go's `top_moves` values (the paper uses KataGo's policy prior), the "
        "games and the training data come from GNU Go self-play (the paper's from KataGo and human "
        "games, ~400M board states), and the models are CPU-sized (the paper's are 50M-300M "
        "parameters trained for days on 8 A100).",
        "",
    ]
    path.write_text("\n".join(lines))
    return path
