"""The 12 CALVIN tasks VideoWorld evaluates, their success checks, language and initial states.

VideoWorld (Ren et al., CVPR 2025, Sec. 4.3) reports three CALVIN task groups: Push (the six
``push_{red,blue,pink}_block_{left,right}``), Open/Close (the drawer) and Turn on/off (lightbulb
and LED). A check compares the state at the start of the episode with the current one, as
CALVIN's task oracle does: a push succeeds when the block's x moved by more than 0.1 m in that
direction and it rests on the same surface at the start and now; the drawer when its joint
changed by more than +0.12 / -0.12 m; a light when its state flipped the right way.

Every task has training phrasings and held-out phrasings of its instruction (the held-out ones
test language generalisation). ``sample_initial_state`` draws a scene in which the task is
possible (drawer closed for open_drawer, light off for turn_on_*, room to push, ...).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .scene import BLOCKS, JOINT_RANGE

PUSH_DISTANCE = 0.1
DRAWER_DISTANCE = 0.12
BLOCK_REGION = ((-0.22, 0.22), (-0.20, -0.04))  # x, y ranges on the table top
MIN_BLOCK_GAP = 0.09
GROUPS = ("push", "open_close", "turn_on_off")


@dataclass(frozen=True)
class Task:
    """One CALVIN task: its group, success check and instructions (train / held-out)."""

    name: str
    group: str
    check: Callable[[dict, dict], bool]
    train_instructions: tuple[str, ...]
    heldout_instructions: tuple[str, ...]


def _push_check(color: str, sign: float) -> Callable[[dict, dict], bool]:
    def check(start: dict, now: dict) -> bool:
        moved = sign * (now["blocks"][color][0] - start["blocks"][color][0])
        same_surface = (
            bool(start["surfaces"][color]) and start["surfaces"][color] == now["surfaces"][color]
        )
        return moved > PUSH_DISTANCE and same_surface

    return check


def _drawer_check(sign: float) -> Callable[[dict, dict], bool]:
    def check(start: dict, now: dict) -> bool:
        return sign * (now["joints"]["drawer"] - start["joints"]["drawer"]) > DRAWER_DISTANCE

    return check


def _light_check(light: str, on: bool) -> Callable[[dict, dict], bool]:
    def check(start: dict, now: dict) -> bool:
        return start[light] != on and now[light] == on

    return check


def _build() -> dict[str, Task]:
    tasks: dict[str, Task] = {}
    for color in BLOCKS:
        for side, sign, adverb in (("left", -1.0, "leftwards"), ("right", 1.0, "rightwards")):
            tasks[f"push_{color}_block_{side}"] = Task(
                f"push_{color}_block_{side}",
                "push",
                _push_check(color, sign),
                (
                    f"push the {color} block to the {side}",
                    f"push the {color} block {side}",
                    f"move the {color} block to the {side} by pushing it",
                ),
                (
                    f"slide the {color} block {adverb}",
                    f"nudge the {color} block towards the {side}",
                ),
            )
    tasks["open_drawer"] = Task(
        "open_drawer",
        "open_close",
        _drawer_check(1.0),
        ("open the drawer", "pull the drawer open", "pull the handle to open the drawer"),
        ("slide the drawer out", "grab the drawer handle and open it"),
    )
    tasks["close_drawer"] = Task(
        "close_drawer",
        "open_close",
        _drawer_check(-1.0),
        ("close the drawer", "push the drawer closed", "push the drawer in"),
        ("slide the drawer shut", "shut the drawer"),
    )
    for light, thing, colour, device in (
        ("lightbulb", "lightbulb", "yellow", "switch"),
        ("led", "led", "green", "button"),
    ):
        for state, on in (("on", True), ("off", False)):
            direction = ("up" if on else "down") if device == "switch" else ""
            act = f"move the switch {direction}" if device == "switch" else "press the button"
            tasks[f"turn_{state}_{light}"] = Task(
                f"turn_{state}_{light}",
                "turn_on_off",
                _light_check(light, on),
                (
                    f"turn {state} the {thing}",
                    f"{act} to turn {state} the {thing}",
                    f"switch {state} the {colour} light",
                ),
                (
                    f"make the {colour} light go {'bright' if on else 'dark'}",
                    f"{'light up' if on else 'put out'} the {thing} using the {device}",
                ),
            )
    return tasks


TASKS: dict[str, Task] = _build()
TASK_NAMES: tuple[str, ...] = tuple(TASKS)


def get_task(name: str) -> Task:
    if name not in TASKS:
        raise KeyError(f"unknown task {name!r}: use one of {', '.join(TASK_NAMES)}")
    return TASKS[name]


def tasks_in_group(group: str) -> list[str]:
    if group not in GROUPS:
        raise KeyError(f"unknown task group {group!r}: use one of {GROUPS}")
    return [t.name for t in TASKS.values() if t.group == group]


def instruction(task: str, rng: np.random.Generator, split: str = "train") -> str:
    """A phrasing of ``task``'s instruction from the ``train`` or ``heldout`` set."""
    t = get_task(task)
    if split not in ("train", "heldout"):
        raise ValueError(f"instruction split {split!r}: use 'train' or 'heldout'")
    options = t.train_instructions if split == "train" else t.heldout_instructions
    return options[int(rng.integers(len(options)))]


def _push_target(task: str) -> tuple[str, float] | None:
    parts = task.split("_")
    if parts[0] != "push":
        return None
    return parts[1], (1.0 if parts[-1] == "right" else -1.0)


def sample_blocks(task: str, rng: np.random.Generator, max_tries: int = 1000) -> dict:
    """Block xy and yaw on the table; for a push task the pushed block has room to move
    >= 0.15 m that way and no other block lies in its lane."""
    (x0, x1), (y0, y1) = BLOCK_REGION
    target = _push_target(task)
    for _ in range(max_tries):
        pos = {n: np.array([rng.uniform(x0, x1), rng.uniform(y0, y1)]) for n in BLOCKS}
        if target is not None:
            color, sign = target
            lo, hi = (x0, x1 - 0.14) if sign > 0 else (x0 + 0.14, x1)
            pos[color][0] = rng.uniform(lo, hi)
        names = list(BLOCKS)
        if any(
            np.linalg.norm(pos[a] - pos[b]) < MIN_BLOCK_GAP
            for i, a in enumerate(names)
            for b in names[i + 1 :]
        ):
            continue
        if target is not None:
            c = pos[color]
            blocked = False
            for other in BLOCKS:
                if other == color:
                    continue
                dx = sign * (pos[other][0] - c[0])
                if abs(pos[other][1] - c[1]) < 0.09 and -0.12 < dx < 0.30:
                    blocked = True
            if blocked:
                continue
        yaw = {n: float(rng.uniform(-np.pi / 2, np.pi / 2)) for n in BLOCKS}
        return {n: (pos[n], yaw[n]) for n in BLOCKS}
    raise RuntimeError(f"could not place the blocks for task {task!r} in {max_tries} tries")


def sample_initial_state(task: str, rng: np.random.Generator) -> dict:
    """A random scene (articulations, LED, blocks) in which ``task`` can be done."""
    get_task(task)
    state = {
        "slide_door": rng.uniform(0, JOINT_RANGE["slide_door"]),
        "drawer": rng.uniform(0, JOINT_RANGE["drawer"]),
        "switch": rng.uniform(0, JOINT_RANGE["switch"]),
        "led": bool(rng.integers(2)),
    }
    half = 0.5 * JOINT_RANGE["switch"]
    if task == "open_drawer":
        state["drawer"] = rng.uniform(0.0, 0.05)
    elif task == "close_drawer":
        state["drawer"] = rng.uniform(0.16, JOINT_RANGE["drawer"])
    elif task == "turn_on_lightbulb":
        state["switch"] = rng.uniform(0.0, half - 0.012)
    elif task == "turn_off_lightbulb":
        state["switch"] = rng.uniform(half + 0.012, JOINT_RANGE["switch"])
    elif task.endswith("_led"):
        state["led"] = task == "turn_off_led"
    state["blocks"] = sample_blocks(task, rng)
    return state
