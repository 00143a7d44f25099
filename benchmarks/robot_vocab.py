"""Which held-out instruction phrasings can the robot agents tell apart at all (issue 10)?

The robot transformers embed an instruction as the mean of learned word embeddings over the words
of the training phrasings (:class:`videoworld.ar.vocab.WordVocab`); a held-out word becomes
``<unk>``. For each held-out phrasing of :mod:`videoworld.envs.tasks` this prints its unknown
words and the tasks whose training words share the most of its known words. When that best
overlap is shared by several tasks, the known words alone cannot say which task is meant
("ambiguous"): an agent can only guess among them. The last line counts them.

    .venv/bin/python -m benchmarks.robot_vocab [--config configs/robot/ar_oracle.yaml]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import yaml

from videoworld.ar.vocab import WordVocab
from videoworld.envs.tasks import TASKS


def best_tasks(known: set[str], task_words: dict[str, set[str]]) -> list[str]:
    """The tasks whose training words share the most of ``known`` (all of the ties)."""
    overlap = {name: len(known & words) for name, words in task_words.items()}
    top = max(overlap.values())
    return [name for name, n in overlap.items() if n == top]


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--config", type=Path, default=Path("configs/robot/ar_oracle.yaml"))
    args = p.parse_args(argv)
    vocab = set(yaml.safe_load(args.config.read_text())["model"]["init_args"]["layout"]["words"])
    task_words = {
        name: {w for text in t.train_instructions for w in WordVocab.split(text)}
        for name, t in TASKS.items()
    }
    ambiguous = total = 0
    for name, task in TASKS.items():
        for text in task.heldout_instructions:
            words = WordVocab.split(text)
            unknown = [w for w in words if w not in vocab]
            best = best_tasks(set(words) - set(unknown), task_words)
            unclear = len(best) > 1 or best != [name]
            ambiguous += unclear
            total += 1
            print(
                f"{name:22s} {text!r}: unknown {unknown}, "
                f"best match {best}{'  <- ambiguous' if unclear else ''}"
            )
    print(f"{ambiguous} of {total} held-out phrasings do not single out their task")


if __name__ == "__main__":
    main()
