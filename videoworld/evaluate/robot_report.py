"""``runs/robot/report.md``: the robot closed-loop results beside the paper's Table 2.

Rows: the scripted expert, the action-supervised transformer oracle, the video-only transformer
(no LDM) and VideoWorld; columns: success % per task group (Push, Open/Close, Turn on/off) with
the rollout count, ours beside the paper's number. A second table splits each group by the
instruction phrasing (training vs held-out), a third lists every task. ``robot_success.png``
(beside the report) is a grouped bar chart of ours against the paper.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from videoworld.envs.tasks import GROUPS

GROUP_TITLES = {"push": "Push", "open_close": "Open/Close", "turn_on_off": "Turn on/off"}
ROW_TITLES = {
    "expert": "Scripted expert",
    "oracle": "Transformer oracle (action labels)",
    "video-only": "Transformer, video only (no LDM)",
    "videoworld": "VideoWorld",
    "random": "Random actions (chance level)",
}
#: Table 2 of the paper (CALVIN success %, Push / Open/Close / Turn on/off)
PAPER_TABLE2 = {
    "oracle": (75.4, 95.3, 96.2),
    "video-only": (17.3, 24.1, 19.2),
    "videoworld": (56.2, 75.4, 72.1),
}


def _pct(cell: dict | None) -> str:
    if not cell or not cell.get("n"):
        return "-"
    return f"{100 * cell['success']:.1f} (n={cell['n']})"


def _paper(agent: str, i: int) -> str:
    return f"{PAPER_TABLE2[agent][i]:.1f}" if agent in PAPER_TABLE2 else "-"


def _order(summary: dict) -> list[str]:
    return [a for a in ROW_TITLES if a in summary] + [a for a in summary if a not in ROW_TITLES]


def markdown(
    summary: dict[str, Any],
    chart: str | None = None,
    videos: Path | None = None,
    max_steps: int | None = None,
) -> str:
    limit = f"at most {max_steps} steps" if max_steps else "at most the configured step limit"
    lines = [
        "# Robot closed loop (paper Sec. 4.3, Table 2)",
        "",
        f"Success % of single-task rollouts ({limit}; CALVIN: 360) from initial layouts the "
        "training data did not use; ours (n = rollouts) | the paper's CALVIN number.",
        "",
        "| Agent | "
        + " | ".join(f"{GROUP_TITLES[g]} ours | paper" for g in GROUPS)
        + " | All ours |",
        "|---|" + "---|---|" * len(GROUPS) + "---|",
    ]
    for agent in _order(summary):
        res = summary[agent]
        cells = [f"{_pct(res['groups'].get(g))} | {_paper(agent, i)}" for i, g in enumerate(GROUPS)]
        lines.append(
            f"| {ROW_TITLES.get(agent, agent)} | " + " | ".join(cells) + f" | {_pct(res['all'])} |"
        )
    lines += [
        "",
        "## By instruction phrasing (training vs held-out)",
        "",
        "| Agent | Phrasing | " + " | ".join(GROUP_TITLES[g] for g in GROUPS) + " | All |",
        "|---|---|" + "---|" * len(GROUPS) + "---|",
    ]
    for agent in _order(summary):
        res = summary[agent]
        for split, groups in res["groups_by_split"].items():
            cells = [_pct(groups.get(g)) for g in GROUPS]
            lines.append(
                f"| {ROW_TITLES.get(agent, agent)} | {split} | "
                + " | ".join(cells)
                + f" | {_pct(res['splits'].get(split))} |"
            )
    tasks = sorted({t for res in summary.values() for t in res["tasks"]})
    agents = _order(summary)
    lines += [
        "",
        "## Per task",
        "",
        "| Task | " + " | ".join(agents) + " |",
        "|---|" + "---|" * len(agents),
    ]
    for t in tasks:
        lines.append(
            f"| {t} | " + " | ".join(_pct(summary[a]["tasks"].get(t)) for a in agents) + " |"
        )
    if chart:
        lines += ["", f"![success per group]({chart})"]
    if videos is not None and videos.is_dir():
        names = sorted(p.name for p in videos.glob("*.mp4"))
        if names:
            lines += [
                "",
                f"Rollout videos (mp4v; learned agents: observation | generated next frame) in `{videos}`:",
                "",
                *[f"- {n}" for n in names],
            ]
    return "\n".join(lines) + "\n"


def bar_chart(summary: dict[str, Any], path: Path) -> None:
    """Grouped bars per task group: each agent's success (solid) and the paper's (hatched)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    agents = _order(summary)
    fig, ax = plt.subplots(figsize=(8, 3.6))
    width = 0.8 / (2 * len(agents))
    for k, agent in enumerate(agents):
        ours = [100 * summary[agent]["groups"].get(g, {"success": 0})["success"] for g in GROUPS]
        xs = [i + (2 * k) * width - 0.4 + width / 2 for i in range(len(GROUPS))]
        bars = ax.bar(xs, ours, width, label=f"{agent} (ours)")
        if agent in PAPER_TABLE2:
            ax.bar(
                [x + width for x in xs],
                PAPER_TABLE2[agent],
                width,
                color=bars[0].get_facecolor(),
                alpha=0.4,
                hatch="//",
                label=f"{agent} (paper)",
            )
    ax.set_xticks(range(len(GROUPS)), [GROUP_TITLES[g] for g in GROUPS])
    ax.set_ylabel("success %")
    ax.set_ylim(0, 100)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_robot_report(
    summary: dict[str, Any],
    path: Path,
    videos: Path | None = None,
    max_steps: int | None = None,
) -> Path:
    """Write the markdown report and ``robot_success.png`` beside it; returns the report path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    chart = path.parent / "robot_success.png"
    bar_chart(summary, chart)
    path.write_text(markdown(summary, chart.name, videos, max_steps))
    return path
