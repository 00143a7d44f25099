"""The robot recipe writes a tiny clip + episode shard set that reads back, and resumes."""

from __future__ import annotations

import tarfile

import numpy as np

from data_recipes.robot_demos import RobotDemosConfig, generate, main
from data_recipes.robot_samples import untile
from videoworld.data.shards import decode_member, list_shards, read_manifest


def _samples(split_dir):
    out = {}
    for shard in list_shards(split_dir):
        with tarfile.open(shard) as tar:
            for m in tar.getmembers():
                key, name = m.name.split(".", 1)
                out.setdefault(key, {})[name] = decode_member(name, tar.extractfile(m).read())
    return out


def test_recipe_writes_clips_and_episodes(tmp_path):
    cfg = RobotDemosConfig(
        out=str(tmp_path),
        train_episodes=2,
        val_episodes=1,
        episodes_per_shard=1,
        image_size=16,
        H=3,
        frame_stride=2,
        clip_every=5,
        workers=1,
        tasks=("turn_on_led", "turn_off_lightbulb"),
    )
    summary = generate(cfg, progress=False)
    assert summary["shards_written"] == 3 and summary["successes"] == 3
    for split, n_eps in (("train", 2), ("val", 1)):
        m = read_manifest(tmp_path / "frames" / split)
        assert m["complete"] and m["H"] == 3 and m["shapes"]["frames.png"] == [16, 64, 3]
        clips = _samples(tmp_path / "frames" / split)
        assert len(clips) == m["num_samples"] > 0
        key, clip = sorted(clips.items())[0]
        meta = clip["meta.json"]
        assert key == f"e{meta['episode']:06d}_t{meta['step']:04d}"
        assert clip["frames.png"].shape == (16, 64, 3) and clip["frames.png"].dtype == np.uint8
        assert untile(clip["frames.png"]).shape == (4, 16, 16, 3)
        assert np.asarray(meta["actions"]).shape == (6, 7)  # H * stride relative actions
        assert np.asarray(meta["robot_obs"]).shape == (4, 15) and np.asarray(
            meta["scene_obs"]
        ).shape == (4, 24)
        assert meta["success"] and meta["task"] in cfg.tasks and meta["instruction"]
        episodes = _samples(tmp_path / "episodes" / split)
        assert len(episodes) == n_eps
        ep = episodes[f"e{meta['episode']:06d}"]
        t = ep["meta.json"]["num_steps"]
        assert ep["frames.png"].shape == (16, 16 * (t + 1), 3) and ep["actions.npy"].shape == (t, 7)
        assert ep["robot_obs.npy"].shape == (t + 1, 15) and ep["scene_obs.npy"].shape == (t + 1, 24)
        # the clip is a window of the episode
        s = meta["step"]
        np.testing.assert_array_equal(
            clip["frames.png"][:, :16], ep["frames.png"][:, 16 * s : 16 * (s + 1)]
        )
        np.testing.assert_allclose(meta["actions"], ep["actions.npy"][s : s + 6], atol=1e-5)
        # clean demonstrations: the expert's own actions are the executed ones
        np.testing.assert_array_equal(ep["expert_actions.npy"], ep["actions.npy"])
        np.testing.assert_allclose(meta["expert_actions"], meta["actions"], atol=0)
    assert read_manifest(tmp_path / "frames" / "val")["num_shards"] == 1
    params = read_manifest(tmp_path / "frames" / "val")["params"]
    assert "perturb" not in params and "motion" not in params  # as before the options
    assert RobotDemosConfig(motion="sync").params()["motion"] == "sync"
    # a second run finds everything complete
    assert generate(cfg, progress=False)["shards_written"] == 0


def test_recipe_cli_help(capsys):
    import pytest

    with pytest.raises(SystemExit) as e:
        main(["--help"])
    out = capsys.readouterr().out
    assert e.value.code == 0 and "--frame-stride" in out and "--motion" in out


def test_a_shard_does_not_depend_on_what_its_worker_ran_before(tmp_path):
    """The pool hands shards to whichever worker is free, so a shard must come out the same
    whatever its worker recorded before. PyBullet's restoreState does not undo all an earlier
    episode left, so each shard gets a new simulation (the old one closed), and shard 1 alone
    equals shard 1 after shard 0 in the same process. (Two full default-tier runs with one
    simulation per worker differed in 5 of 1152 episodes; this small run did not show it.)"""
    from data_recipes.robot_demos import _ENV, fresh_env, write_unit

    def members(root, index):
        with tarfile.open(list_shards(root / "episodes" / "train")[index]) as tar:
            return {m.name: tar.extractfile(m).read() for m in tar.getmembers()}

    def config(out):
        return RobotDemosConfig(
            out=str(out), train_episodes=2, episodes_per_shard=1, image_size=16, H=2,
            clip_every=4, workers=1, tasks=("push_red_block_left", "push_blue_block_right"),
        )  # fmt: skip

    fresh_env()
    write_unit((config(tmp_path / "alone"), "train", 1, [1]))
    write_unit((config(tmp_path / "after"), "train", 0, [0]))
    (before,) = _ENV.values()
    write_unit((config(tmp_path / "after"), "train", 1, [1]))
    (used,) = _ENV.values()
    assert used is not before and before.scene is None  # closed, not restored
    alone, after = members(tmp_path / "alone", 0), members(tmp_path / "after", 1)
    assert sorted(alone) == sorted(after) and any(n.endswith("actions.npy") for n in alone)
    assert all(alone[n] == after[n] for n in alone), [n for n in alone if alone[n] != after[n]]
