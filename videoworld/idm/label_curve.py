"""Accuracy against label fraction: the IDM trained on 1%, 5%, 20%, 100% of the labelled games.

The paper's point (supplement A) is that the IDM needs few labels because the LDM codes and the
predicted frame already carry the change. This script trains one IDM per fraction from scratch
(``init_ckpt`` null: a pre-training saw the config's own labels) with the same config and steps
(``videoworld fit``, each run in ``<out>/f<fraction>/``, chosen subsets nested:
see :func:`videoworld.idm.data.labelled_groups`), then writes ``<out>/label_curve.json`` and
``<out>/label_curve.png`` (Go: move accuracy given the true next frame, and given the AR's
generated frame and codes when the config has ``ar_ckpt``; robot: mean MSE of the
continuous dims and gripper accuracy, against the fraction, annotated with the labelled samples).

Run: ``videoworld idm label-curve --config configs/idm.yaml --fractions 0.01 0.05 0.2 1.0``
(extra ``--section.key value`` arguments go to every ``fit``).
"""

from __future__ import annotations

import argparse
import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

DEFAULT_FRACTIONS = (0.01, 0.05, 0.2, 1.0)


def _data_args(config: str, overrides: Sequence[str]) -> dict[str, Any]:
    """The config's data init_args, env interpolations resolved, ``--data.init_args.k v`` applied."""
    from omegaconf import OmegaConf

    cfg = OmegaConf.to_container(OmegaConf.load(config), resolve=True)
    args = dict(cfg["data"]["init_args"])
    it = iter(overrides)
    for flag in it:
        if flag.startswith("--data.init_args."):
            value = flag.split("=", 1)[1] if "=" in flag else next(it)
            key = flag.split("=", 1)[0].removeprefix("--data.init_args.")
            args[key] = (
                None if value == "null" else json.loads(value) if value[:1].isdigit() else value
            )
    return args


def _upstream_ckpts(config: str, overrides: Sequence[str]) -> list[str]:
    """``--model.init_args.<k>_ckpt`` overrides holding the config's upstream checkpoints resolved
    with the caller's ``$VW_RUNS`` (each fit runs with ``VW_RUNS`` pointing at its own folder)."""
    from omegaconf import OmegaConf

    model = OmegaConf.to_container(OmegaConf.load(config), resolve=True)["model"]["init_args"]
    out = []
    for key in ("ldm_ckpt", "ar_ckpt", "tokenizer_ckpt"):
        flag = f"--model.init_args.{key}"
        if model.get(key) is not None and not any(o.split("=")[0] == flag for o in overrides):
            out += [flag, str(Path(model[key]).resolve())]
    return out


def run_fraction(config: str, fraction: float, run_root: Path, overrides: Sequence[str]) -> dict:
    """Train one IDM with ``label_fraction=fraction`` under ``run_root``; return its metrics."""
    from videoworld.cli import main as cli_main
    from videoworld.idm.data import IDMData

    data_args = {**_data_args(config, overrides), "label_fraction": fraction, "label_games": None}
    labelled = IDMData(**data_args).labelled_subset()["summary"]["labelled_samples"]
    batch = min(int(data_args.get("batch_size", 32)), labelled)  # tiny subsets: smaller batches
    upstream = _upstream_ckpts(config, overrides)
    previous = os.environ.get("VW_RUNS")
    os.environ["VW_RUNS"] = str(run_root)
    try:
        cli_main(
            [
                "fit",
                "--config",
                config,
                *overrides,
                *upstream,
                "--data.init_args.label_fraction",
                str(fraction),
                "--data.init_args.label_games",
                "null",
                "--data.init_args.batch_size",
                str(batch),
                # each fraction from scratch: a pre-training (init_ckpt) saw the config's labels
                "--model.init_args.init_ckpt",
                "null",
            ]
        )
    finally:
        if previous is None:
            os.environ.pop("VW_RUNS", None)
        else:
            os.environ["VW_RUNS"] = previous
    found = sorted(run_root.rglob("idm_metrics.json"))
    if not found:
        raise FileNotFoundError(f"no idm_metrics.json under {run_root}: the fit wrote no metrics")
    return json.loads(found[0].read_text())


def plot(points: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    domain = points[0]["domain"]
    fracs = [p["fraction"] for p in points]
    fig, ax = plt.subplots(figsize=(5, 3.5))
    if domain == "go":
        ys = [p["move_accuracy"] for p in points]
        ax.plot(fracs, ys, "o-", label="IDM (true next frame + LDM codes)")
        gen = [p.get("move_accuracy_generated") for p in points]
        if all(g is not None for g in gen):
            ax.plot(fracs, gen, "s--", label="IDM (AR-generated frame + codes)")
        reader = [p.get("reader_accuracy") for p in points]
        if reader[0] is not None:
            ax.axhline(reader[0], ls="--", c="grey", label="pixel reader (no labels)")
        ax.set_ylabel("move accuracy (val)")
        ax.set_ylim(0, 1.02)
    else:
        ys = [p["gripper_accuracy"] for p in points]
        ax.plot(fracs, ys, "o-", label="gripper accuracy")
        ax2 = ax.twinx()
        ax2.plot(
            fracs, [p["mse_continuous_mean"] for p in points], "s--", c="C1", label="MSE xyz+Euler"
        )
        ax2.set_ylabel("MSE (val)")
        ax.set_ylabel("gripper accuracy (val)")
    for p, y in zip(points, ys):
        ax.annotate(
            f"{p['labelled_samples']}",
            (p["fraction"], y),
            textcoords="offset points",
            xytext=(0, 6),
            ha="center",
            fontsize=7,
        )
    ax.set_xscale("log")
    ax.set_xlabel("labelled share of train games / episodes (numbers: samples)")
    ax.legend(loc="lower right", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: Sequence[str] | None = None, prog: str = "videoworld idm label-curve") -> int:
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n\n")[0])
    parser.add_argument("--config", default="configs/idm.yaml")
    parser.add_argument("--fractions", type=float, nargs="+", default=list(DEFAULT_FRACTIONS))
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="output folder (default $VW_RUNS/<domain>/idm_label_curve)",
    )
    args, overrides = parser.parse_known_args(argv)
    out = (
        args.out
        or Path(os.environ.get("VW_RUNS", "runs"))
        / ("robot" if "robot" in args.config else "go")
        / "idm_label_curve"
    )
    out.mkdir(parents=True, exist_ok=True)
    points = []
    for fraction in sorted(args.fractions):
        record = run_fraction(args.config, fraction, out / f"f{fraction:g}", overrides)
        val, lab = record["val"], record["labelled"]
        point = {
            "fraction": fraction,
            "domain": record["domain"],
            "labelled_samples": lab["labelled_samples"],
            "labelled_groups": lab["labelled_groups"],
            "global_step": record["global_step"],
        }
        if record["domain"] == "go":
            point["move_accuracy"] = val["move_accuracy_true_next_frame"]
            point["move_accuracy_generated"] = val.get("move_accuracy_generated")
            point["reader_accuracy"] = val.get("reader_accuracy")
        else:
            point["mse_continuous_mean"] = val["mse_continuous_mean"]
            point["gripper_accuracy"] = val["gripper_accuracy"]
        points.append(point)
        print(json.dumps(point))
    (out / "label_curve.json").write_text(
        json.dumps(
            {"config": args.config, "overrides": list(overrides), "points": points}, indent=1
        )
    )
    plot(points, out / "label_curve.png")
    print(f"label curve: {out / 'label_curve.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
