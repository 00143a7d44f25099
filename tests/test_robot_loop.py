"""Robot closed loop (issue 10): the AR robot data's K-step windows, the evaluation's seeds and
summaries, and one smoke closed loop end to end through real smoke-tier checkpoints.

The end-to-end test writes a tiny robot dataset (one task, 32 px, H = 2, a clip every step) with
``data_recipes/robot_demos.py``, trains every robot smoke stage through the real CLI
(``videoworld fit|predict --config configs/robot/smoke/<stage>.yaml``) and runs
``videoworld test --config configs/robot/smoke/eval.yaml`` (a few closed-loop steps per agent).
"""

from __future__ import annotations

import json
from itertools import islice
from pathlib import Path
from types import SimpleNamespace

import pytest
import yaml

from videoworld.ar.robot_data import ARRobotData, OracleRobotData, _windows, windows_in
from videoworld.evaluate.robot_module import summarise

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "configs" / "robot" / "smoke"


def test_windows_stay_inside_an_episode():
    clips = [
        {"__key__": f"e{e:06d}_t{t:04d}", "__shard__": "s", "__index__": i}
        for i, (e, t) in enumerate([(0, 0), (0, 1), (0, 2), (1, 0), (1, 1), (2, 0)])
    ]
    wins = list(_windows(iter(clips), steps=2, every=1))
    keys = [[p["__key__"] for p in w["parts"]] for w in wins]
    assert keys == [
        ["e000000_t0000", "e000000_t0001"],
        ["e000000_t0001", "e000000_t0002"],
        ["e000001_t0000", "e000001_t0001"],
    ]
    assert [windows_in(n, 2, 1) for n in (3, 2, 1)] == [2, 1, 0]


def test_ar_robot_data_is_label_free():
    assert ARRobotData.label_free and "meta.json" not in str(ARRobotData(ldm="codes").sources)
    assert not OracleRobotData.label_free  # the oracle baseline reads actions on purpose


def test_summary_splits_groups_and_phrasings():
    recs = [
        {
            "agent": "a",
            "task": "open_drawer",
            "group": "open_close",
            "instruction_split": s,
            "success": ok,
        }
        for s, ok in (("train", True), ("train", False), ("heldout", True))
    ]
    res = summarise(recs)["a"]
    assert res["groups"]["open_close"] == {"success": pytest.approx(2 / 3), "n": 3}
    assert res["splits"]["train"]["success"] == 0.5 and res["splits"]["heldout"]["success"] == 1.0


@pytest.fixture(scope="module")
def robot_root(tmp_path_factory) -> Path:
    from data_recipes.robot_demos import main as demos

    root = tmp_path_factory.mktemp("robot")
    demos(
        [
            "--out",
            str(root / "data" / "robot"),
            "--tasks",
            "open_drawer",
            "--train-episodes",
            "2",
            "--val-episodes",
            "1",
            "--image-size",
            "32",
            "--H",
            "2",
            "--clip-every",
            "1",
            "--workers",
            "1",
            "--episodes-per-shard",
            "1",
            "--quiet",
        ]
    )
    return root


def test_smoke_closed_loop_end_to_end(robot_root, monkeypatch):
    """Every robot smoke stage through the CLI, then a few closed-loop steps of one task."""
    from videoworld.cli import main

    monkeypatch.setenv("VW_DATA", str(robot_root / "data"))
    monkeypatch.setenv("VW_RUNS", str(robot_root / "runs"))
    runs = robot_root / "runs" / "robot"
    quiet = ["--trainer.enable_progress_bar", "false"]
    short = [
        *quiet,
        "--trainer.max_steps",
        "6",
        "--trainer.val_check_interval",
        "6",
    ]  # stages train in seconds
    for stage, export in (("tokenizer", "tokens"), ("ldm", "codes")):
        main(["fit", "--config", str(SMOKE / f"{stage}.yaml"), *short])
        for split in ("train", "val"):
            main(
                [
                    "predict",
                    "--config",
                    str(SMOKE / f"{stage}.yaml"),
                    "--ckpt_path",
                    str(runs / stage / "checkpoints" / "best.ckpt"),
                    "--data.init_args.predict_split",
                    split,
                    "--data.init_args.batch_size",
                    "64",
                ]
            )
        assert (robot_root / "data" / "robot" / export / "train" / "manifest.json").is_file()
    for stage in ("ar", "ar_video_only", "ar_oracle", "idm"):
        main(
            ["fit", "--config", str(SMOKE / f"{stage}.yaml"), *(short if stage == "idm" else quiet)]
        )
        assert (runs / stage / "checkpoints" / "best.ckpt").is_file(), stage
    # the IDM regresses the clips' next 2 actions (chunk, as the default's 8), which the closed
    # loop below executes as a temporal ensemble
    from videoworld.idm.module import load_idm

    assert load_idm(runs / "idm" / "checkpoints" / "best.ckpt").out_dim == 2 * 7
    # the IDM was fine-tuned on the AR's generated inputs and scored on them too
    idm_val = json.loads((runs / "idm" / "idm_metrics.json").read_text())["val"]
    assert idm_val["mse_generated_continuous_mean"] >= 0.0
    _check_generated_inputs(runs, robot_root / "data" / "robot")
    # the oracle's action chunks, read off the exported shards: step k's next `chunk` actions
    import torch

    from videoworld.data.shards import first_members

    data = robot_root / "data" / "robot"
    (w,) = islice(OracleRobotData(data_dir=data, steps=2, chunk=2).dataset("train", False), 1)
    metas = first_members(data / "frames" / "train", "meta.json", 2)
    assert w["actions"].shape == (2, 2, 7)
    for k in range(2):
        torch.testing.assert_close(w["actions"][k], torch.tensor(metas[k]["actions"][:2]))
    # action_space target: xyz are the controller's targets after each action, rebuilt from the
    # episode's reset state and actions; Euler and gripper stay the relative ones
    from videoworld.envs.tabletop import commanded_targets, target_to_unit

    (w,) = islice(
        OracleRobotData(data_dir=data, steps=2, chunk=2, action_space="target").dataset(
            "train", False
        ),
        1,
    )
    ep = {
        m: first_members(data / "episodes" / "train", m, 1)[0]
        for m in ("robot_obs.npy", "actions.npy")
    }
    want = target_to_unit(commanded_targets(ep["robot_obs.npy"], ep["actions.npy"]))
    for k in range(2):  # the window starts at t = 0: step k's chunk is the targets after k, k+1
        torch.testing.assert_close(
            w["actions"][k, :, :3], torch.tensor(want[k + 1 : k + 3]).float()
        )
        torch.testing.assert_close(
            w["actions"][k, :, 3:], torch.tensor(metas[k]["actions"][:2])[:, 3:]
        )
    assert w["action_space"] == "target"
    with pytest.raises(ValueError, match="set data.init_args.action_space"):
        from videoworld.ar.oracle import OracleModule

        init = yaml.safe_load((SMOKE / "ar_oracle.yaml").read_text())["model"]["init_args"]
        batch = {
            k: [v] if k in ("instruction", "action_space") else v[None]
            for k, v in w.items()
            if not k.startswith("__")
        }
        OracleModule(**{**init, "chunk": 2, "action_space": "relative"}).loss(batch)
    with pytest.raises(ValueError, match="use chunk <= H"):
        next(iter(OracleRobotData(data_dir=data, steps=2, chunk=3).dataset("train", False)))
    # proprioception: the robot state recorded with each step's first frame
    (w,) = islice(OracleRobotData(data_dir=data, steps=2, proprio=True).dataset("train", False), 1)
    assert w["robot_obs"].shape == (2, 15)
    for k in range(2):
        torch.testing.assert_close(w["robot_obs"][k], torch.tensor(metas[k]["robot_obs"][0]))
    main(["test", "--config", str(SMOKE / "eval.yaml")])
    results = json.loads((runs / "eval" / "eval.json").read_text())
    assert set(results["summary"]) == {"expert", "oracle", "video-only", "videoworld", "random"}
    for rec in results["rollouts"]:
        assert rec["task"] == "open_drawer" and 1 <= rec["steps"] <= 6
        assert rec["seed"] >= 100_000_000  # evaluation layouts are not the recipe's
    assert {r["instruction_split"] for r in results["rollouts"]} == {"train", "heldout"}
    report = (runs / "report.md").read_text()
    assert "VideoWorld" in report and "56.2" in report  # ours beside the paper's Table 2
    assert f"at most {results['max_steps']} steps" in report  # the limit the rollouts ran under
    assert (runs / "robot_success.png").is_file()
    assert list((runs / "eval" / "videos").glob("videoworld_open_close_*.mp4"))


def _check_generated_inputs(runs: Path, data: Path) -> None:
    """The robot IDM's generated inputs are the AR's greedy step from the closed loop's history:
    the exported frame ids of the last K-1 steps (and the codes of the steps before), rebuilt
    here from the shards directly."""
    import numpy as np
    import torch
    from einops import rearrange

    from videoworld.data.shards import first_members
    from videoworld.idm.generated import RobotGeneratedInputs

    ckpt = "checkpoints/best.ckpt"
    gen = RobotGeneratedInputs(runs / "ar" / ckpt, data, runs / "tokenizer" / ckpt)
    gen.keep = 2  # the smoke AR has K = 2 (one observed step); check a two-step history too
    tokens, codes = (first_members(data / s / "train", f"{s}.npy", 3) for s in ("tokens", "codes"))
    instr = first_members(data / "episodes" / "train", "meta.json", 1)[0]["instruction"]
    hist, past, text = gen.history("e000000_t0002")
    np.testing.assert_array_equal(hist, np.stack([tokens[1][0], tokens[2][0]]))
    np.testing.assert_array_equal(past, codes[1][None])
    assert text == instr
    gen.keep = 1
    hist, past, _ = gen.history("e000000_t0002")
    np.testing.assert_array_equal(hist, tokens[2][:1])
    assert past is None
    with pytest.raises(KeyError, match="make ldm DOMAIN=robot"):
        gen.history("e000099_t0000")
    frames = torch.zeros(2, 3, 32, 32, dtype=torch.uint8)
    nxt, out_codes = gen(["e000000_t0002", "e000000_t0000"], frames)
    assert nxt.dtype == torch.uint8 and nxt.shape == (2, 3, 32, 32) and len(gen) == 2
    want = gen.ar.generate_step(
        torch.from_numpy(tokens[2][:1][None].astype(np.int64)), None, [instr]
    )
    torch.testing.assert_close(out_codes[0], want["codes"][0])
    ids = rearrange(want["next_tokens"], "b (h w) -> b h w", h=gen.ar.cfg.grid[0])
    frame = (gen.ar.tokenizer.decode(ids).float().clamp(0, 1) * 255).round().to(torch.uint8)
    # the frame was decoded in a batch of 2, the reference alone: CPU kernels may round a pixel
    torch.testing.assert_close(nxt[0].int(), frame[0].int(), atol=1, rtol=0)


def test_eval_seeds_avoid_recorded_episodes(robot_root):
    from videoworld.evaluate.robot_data import RobotEvalData

    data = robot_root / "data" / "robot"
    with pytest.raises(
        ValueError, match="first_seed"
    ):  # the recipe reset train episode 0 with seed 0
        RobotEvalData(
            data_dir=data, tasks=["push_red_block_left"], rollouts_per_task=2, first_seed=0
        ).jobs()
    jobs = RobotEvalData(data_dir=data, rollouts_per_group=4).jobs()
    per_group = {
        g: sum(j["group"] == g for j in jobs) for g in ("push", "open_close", "turn_on_off")
    }
    assert per_group == {"push": 6, "open_close": 4, "turn_on_off": 4}  # ceil(4 / tasks) per task


def test_blind_envs_roll_the_frame_free_agents_out_alike(tmp_path):
    """The eval steps the expert and random agents in envs that render nothing unless the
    rollout is filmed; the same job then ends the same way, in the same simulator state."""
    import numpy as np

    from videoworld.evaluate.robot_module import RobotEvalModule

    module = RobotEvalModule(
        agents=["expert", "random"],
        tokenizer_ckpt=None,
        max_steps=40,
        image_size=32,
        videos_per_group=1,
        report=tmp_path / "report.md",
    )
    module.setup("test")
    job = {"task": "open_drawer", "group": "open_close", "seed": 100_000_007}
    job["instruction_split"] = "train"
    for name in ("expert", "random"):
        module._save_video = lambda *args: None  # the filmed twin's mp4 is not under test here
        filmed, blind = module.rollout(name, [job, job])  # the group's first rollout is filmed
        assert module.envs[0].unwrapped.cameras == ("static",)
        assert module.envs[1].unwrapped.cameras == ()
        assert (filmed["success"], filmed["steps"]) == (blind["success"], blind["steps"])
        np.testing.assert_allclose(
            module.envs[0].unwrapped.scene.scene_obs(), module.envs[1].unwrapped.scene.scene_obs()
        )
    assert filmed["steps"] == 40  # random never opens the drawer in 40 steps: both ran out


def test_every_rollout_starts_from_new_simulations(tmp_path):
    """A pooled env reset with ``restoreState`` keeps traces of its earlier episodes (bullet3
    #2982): in session 34 an oracle rollout that fails on a new env succeeded after Push and
    Open/Close rollouts had run in its env. So each rollout builds its envs anew and closes the
    last rollout's: a job ends alike alone and after other jobs, in the same final state."""
    import numpy as np

    from videoworld.evaluate.robot_module import RobotEvalModule

    module = RobotEvalModule(
        agents=["expert"], tokenizer_ckpt=None, max_steps=90, image_size=32, videos_per_group=0,
        report=tmp_path / "report.md",
    )  # fmt: skip
    module.setup("test")
    job = {"task": "push_blue_block_left", "group": "push", "seed": 100_000_011}
    other = {"task": "close_drawer", "group": "open_close", "seed": 100_000_012}
    job["instruction_split"] = other["instruction_split"] = "train"
    (alone,) = module.rollout("expert", [job])
    first = module.envs[0]
    state = first.unwrapped.scene.scene_obs()
    module.rollout("expert", [other, job])
    assert first.unwrapped.scene is None  # the earlier rollout's simulation was closed
    env = module.envs[0]
    (after,) = module.rollout("expert", [job])
    assert module.envs[0] is not env and env.unwrapped.scene is None
    assert (after["success"], after["steps"]) == (alone["success"], alone["steps"])
    assert alone["success"] and alone["steps"] < 90
    np.testing.assert_array_equal(module.envs[0].unwrapped.scene.scene_obs(), state)
    module._close_envs()  # what the end of the test epoch does
    assert module.envs == []


def test_eval_puts_the_agents_models_on_the_trainers_device(tmp_path):
    """``on_test_start`` moves every learned agent's models to the module's device (the trainer's
    GPU in the paper tier); here the meta device stands in for it."""
    import torch

    from videoworld.evaluate.robot_module import RobotEvalModule

    module = RobotEvalModule(agents=["expert"], tokenizer_ckpt=None, report=tmp_path / "r.md")
    module.setup("test")
    shared = torch.nn.Linear(2, 2)  # one tokenizer serves several agents
    videoworld = SimpleNamespace(ar=torch.nn.Linear(2, 2), idm=torch.nn.Linear(2, 2), ldm=None)
    videoworld.tokenizer = shared
    oracle = SimpleNamespace(oracle=torch.nn.Linear(2, 2), tokenizer=shared)
    module.agents |= {"videoworld": videoworld, "oracle": oracle}
    module.to(torch.device("meta"))
    module.on_test_start()
    moved = [videoworld.ar, videoworld.idm, oracle.oracle, shared]
    assert all(m.weight.device.type == "meta" for m in moved)
