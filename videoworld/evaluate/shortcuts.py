"""``videoworld eval go|robot``: shortcuts to the evaluation stages (LightningCLI ``test``).

``videoworld eval go [--config FILE] [--section.key value ...]`` is exactly
``videoworld test --config configs/eval.yaml [...]``.
"""

from __future__ import annotations

from videoworld.cli import run_lightning


def _run(argv: list[str], default: str, prog: str) -> int:
    argv = list(argv)
    if argv[:1] in (["-h"], ["--help"]):
        print(
            f"usage: {prog} [--config FILE] [--section.key value ...]\n\n"
            f"Runs 'videoworld test --config {default}' (LightningCLI); see 'videoworld test --help'."
        )
        return 0
    if "--config" not in argv:
        argv = ["--config", default, *argv]
    run_lightning(["test", *argv])
    return 0


def eval_go(argv: list[str], prog: str = "videoworld eval go") -> int:
    return _run(argv, "configs/eval.yaml", prog)


def eval_robot(argv: list[str], prog: str = "videoworld eval robot") -> int:
    return _run(argv, "configs/robot/eval.yaml", prog)
