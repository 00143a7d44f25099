"""Data of the robot evaluation stage: the seeded rollout jobs (paper Sec. 4.3, Table 2).

For each of the 12 tasks, ``rollouts_per_task`` rollouts, each a job ``{task, group, seed,
instruction_split, index}``. Seeds are ``first_seed + 100_000 * task_index + i``, far from the
data recipe's (``recipe_seed * 1_000_003 + episode``, episode < 500_000 + val episodes); the
module checks that none of them reset a training or validation episode (the ``seed`` field of
``data/robot/episodes/<split>/`` ``meta.json``) so the initial layouts are unseen. Instructions
alternate between the training phrasings and the held-out ones (reported apart). Batches are
``rollouts_per_batch`` jobs, stepped in parallel environments.
"""

from __future__ import annotations

import json
from pathlib import Path

import lightning as L
from torch.utils.data import DataLoader
from webdataset.tariterators import tarfile_samples

from videoworld.data.shards import list_shards

SPLITS = ("train", "heldout")


def training_seeds(data_dir: Path, splits: tuple[str, ...] = ("train", "val")) -> set[int]:
    """Reset seeds of the recorded episodes (``meta.json`` of ``<data_dir>/episodes/<split>``)."""
    seeds: set[int] = set()
    for split in splits:
        for shard in list_shards(data_dir / "episodes" / split):
            for s in tarfile_samples(
                [{"url": str(shard)}], select_files=lambda f: f.endswith("meta.json")
            ):
                seeds.add(int(json.loads(s["meta.json"])["seed"]))
    return seeds


class RobotEvalData(L.LightningDataModule):
    """Rollout jobs of the closed-loop robot evaluation.

    Args:
        data_dir: the robot data root (read only for the training seeds to avoid).
        tasks: task names (default: all 12 of :data:`videoworld.envs.tasks.TASK_NAMES`).
        rollouts_per_task: N seeded rollouts per task.
        rollouts_per_group: if set, overrides ``rollouts_per_task``: this many rollouts per task group,
            spread evenly over its tasks (rounded up), so every group's rate has the same precision
            (100: standard error <= 5 points).
        rollouts_per_batch: rollouts stepped in parallel (one environment each).
        instruction_splits: phrasings to draw from, alternating over the rollouts of a task.
        first_seed: the first evaluation seed.
        check_seeds: refuse seeds that reset a recorded episode (needs the episodes shards).
    """

    def __init__(
        self,
        data_dir: Path = Path("data/robot"),
        tasks: list[str] | None = None,
        rollouts_per_task: int = 10,
        rollouts_per_group: int | None = None,
        rollouts_per_batch: int = 4,
        instruction_splits: list[str] = ["train", "heldout"],  # noqa: B006
        first_seed: int = 100_000_000,
        check_seeds: bool = True,
    ) -> None:
        super().__init__()
        self.save_hyperparameters()
        bad = [s for s in instruction_splits if s not in SPLITS]
        if bad or not instruction_splits:
            raise ValueError(
                f"instruction_splits {instruction_splits}: use a non-empty subset of {SPLITS}"
            )
        from videoworld.envs.tasks import TASK_NAMES

        unknown = [t for t in tasks or [] if t not in TASK_NAMES]
        if unknown:
            raise ValueError(f"unknown tasks {unknown}: choose from {', '.join(TASK_NAMES)}")

    def jobs(self) -> list[dict]:
        from videoworld.envs.tasks import TASK_NAMES, get_task, tasks_in_group

        hp = self.hparams
        tasks = list(hp.tasks or TASK_NAMES)
        out = []
        for task in tasks:
            ti, n = TASK_NAMES.index(task), hp.rollouts_per_task
            if hp.rollouts_per_group:
                n = -(-hp.rollouts_per_group // len(tasks_in_group(get_task(task).group)))
            for i in range(n):
                out.append(
                    {
                        "task": task,
                        "group": get_task(task).group,
                        "seed": hp.first_seed + 100_000 * ti + i,
                        "instruction_split": hp.instruction_splits[i % len(hp.instruction_splits)],
                        "index": i,
                    }
                )
        if hp.check_seeds:
            used = training_seeds(Path(hp.data_dir))
            clash = sorted({j["seed"] for j in out} & used)
            if clash:
                raise ValueError(
                    f"evaluation seeds {clash[:5]} reset recorded training/val episodes: "
                    f"raise data.init_args.first_seed (now {hp.first_seed})"
                )
        return out

    def test_dataloader(self):
        return DataLoader(self.jobs(), batch_size=self.hparams.rollouts_per_batch, collate_fn=list)
