"""The one ``videoworld`` entry point.

- ``videoworld fit|validate|test|predict --config FILE [--section.key value]`` is LightningCLI in
  subclass mode (``class_path`` / ``init_args`` for model and data), with OmegaConf interpolation
  in YAML (``${oc.env:VW_RUNS,runs}``), ``--print_config``, and an overwritable ``config.yaml``.
- ``trainer.precision: bf16-mixed`` (the CPU default configs) trains in fp32 on a CPU without
  native bf16, where bf16 is ~100x slower (:mod:`videoworld.precision`).
- Every other verb (``videoworld data ...``, ``videoworld eval ...``, ``videoworld gtp``) is a
  subcommand registered in :data:`COMMANDS` as ``"module:function"``; the function takes the rest
  of the command line (``argv``) and owns its own ``--help``. Modules are imported only when their
  verb runs, so ``videoworld --help`` stays fast.
"""

from __future__ import annotations

import importlib
import inspect
import os
import sys
from collections.abc import Sequence

LIGHTNING_VERBS = ("fit", "validate", "test", "predict")

#: verb -> {subverb: ("module:function", one-line help)}; a single-level verb uses the key "".
COMMANDS: dict[str, dict[str, tuple[str, str]]] = {
    "data": {},
    "eval": {},
    "gtp": {},
}


def register(verb: str, sub: str, target: str, help_text: str) -> None:
    COMMANDS.setdefault(verb, {})[sub] = (target, help_text)


def _load_registry() -> None:
    """Subcommands contributed by each part of the package (imported lazily: names only)."""
    from videoworld import commands  # noqa: F401  (fills COMMANDS)


def run_lightning(argv: Sequence[str] | None = None) -> None:
    """LightningCLI over any LightningModule / LightningDataModule named in the config."""
    os.environ.setdefault("PYTHONWARNINGS", "ignore::DeprecationWarning")
    import lightning as L

    _cli_class()(
        model_class=L.LightningModule,
        datamodule_class=L.LightningDataModule,
        subclass_mode_model=True,
        subclass_mode_data=True,
        args=None if argv is None else list(argv),
        parser_kwargs={"parser_mode": "omegaconf"},
        save_config_kwargs={"overwrite": True},
        auto_configure_optimizers=False,
    )


def _cli_class() -> type:
    """LightningCLI whose ``trainer.precision`` is resolved for the machine before the trainer is
    built (:func:`videoworld.precision.resolve_precision`: bf16 on a CPU without native bf16
    becomes fp32)."""
    from lightning.pytorch.cli import LightningCLI

    from videoworld.precision import resolve_precision

    class VideoworldCLI(LightningCLI):
        def before_instantiate_classes(self) -> None:
            cfg = self.config[self.subcommand] if self.subcommand else self.config
            trainer = cfg["trainer"]
            trainer["precision"] = resolve_precision(trainer["precision"], trainer["accelerator"])

    return VideoworldCLI


def _usage() -> str:
    lines = [
        "usage: videoworld VERB [...]",
        "",
        "training stages (LightningCLI; see 'videoworld fit --help'):",
        "  fit|validate|test|predict --config configs/<stage>.yaml [--section.key value]",
        "",
        "other commands:",
    ]
    for verb, subs in COMMANDS.items():
        for sub, (_, help_text) in sorted(subs.items()):
            lines.append(f"  {(verb + ' ' + sub).strip():<24} {help_text}")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    """Entry point. Missing inputs (data, checkpoints, engines) end with their message and exit
    code 2 instead of a traceback; set ``VW_DEBUG=1`` to see the traceback."""
    try:
        _main(argv)
    except FileNotFoundError as err:
        if os.environ.get("VW_DEBUG"):
            raise
        print(f"videoworld: error: {err}", file=sys.stderr)
        raise SystemExit(2) from None


def _main(argv: Sequence[str] | None) -> None:
    from_shell = argv is None
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in LIGHTNING_VERBS:
        run_lightning(None if from_shell else argv)
        return
    _load_registry()
    if not argv or argv[0] in ("-h", "--help"):
        print(_usage())
        return
    verb, rest = argv[0], argv[1:]
    if verb not in COMMANDS:
        raise SystemExit(f"videoworld: unknown command {verb!r}\n\n{_usage()}")
    subs = COMMANDS[verb]
    if "" in subs:
        sub, target = "", subs[""][0]
    else:
        if not rest or rest[0] in ("-h", "--help") or rest[0] not in subs:
            names = ", ".join(sorted(subs)) or "(none yet)"
            msg = f"usage: videoworld {verb} {{{names}}} [...]"
            if rest and rest[0] not in ("-h", "--help"):
                raise SystemExit(f"videoworld {verb}: unknown subcommand {rest[0]!r}\n{msg}")
            print(msg)
            for name, (_, help_text) in sorted(subs.items()):
                print(f"  {name:<16} {help_text}")
            return
        sub, rest = rest[0], rest[1:]
        target = subs[sub][0]
    module_name, func_name = target.split(":")
    func = getattr(importlib.import_module(module_name), func_name)
    prog = f"videoworld {verb} {sub}".strip()
    takes_prog = "prog" in inspect.signature(func).parameters
    result = func(rest, prog=prog) if takes_prog else func(rest)
    if isinstance(result, int) and not isinstance(result, bool) and result:
        raise SystemExit(result)


if __name__ == "__main__":  # `python -m videoworld.cli`: use the importable module's registry
    from videoworld.cli import main as _entry

    _entry()
