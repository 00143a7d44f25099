"""One end-to-end smoke pipeline: `make all TIER=smoke` chains every Go stage through real
checkpoints and shards (data -> tokenizer -> LDM -> AR + video-only -> IDM -> eval), and a second
`make all` is a no-op."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest
import torch

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def smoke_pipeline(tmp_path_factory) -> dict[str, Path]:
    base = tmp_path_factory.mktemp("pipeline")
    env = dict(os.environ, VW_DATA=str(base / "data"), VW_RUNS=str(base / "runs"))
    out = subprocess.run(
        ["make", "--no-print-directory", "all", "TIER=smoke"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr[-4000:]
    return {
        "data": base / "data" / "go",
        "runs": base / "runs" / "go",
        "env": env,
        "log": out.stdout,
    }


@pytest.mark.slow
@pytest.mark.gnugo
def test_smoke_chain_writes_every_artifact(smoke_pipeline):
    runs, data = smoke_pipeline["runs"], smoke_pipeline["data"]
    for stage in ("tokenizer", "ldm", "ar", "ar_video_only", "idm"):
        assert (runs / stage / "checkpoints" / "best.ckpt").is_file(), stage
        assert (runs / stage / "config.yaml").is_file(), stage
    for derived in ("tokens", "codes"):
        for split in ("train", "val", "test"):
            manifest = json.loads((data / derived / split / "manifest.json").read_text())
            frames = json.loads((data / "frames" / split / "manifest.json").read_text())
            assert manifest["shard_counts"] == frames["shard_counts"], (derived, split)
    report = (runs / "report.md").read_text()
    assert "Best-Action Acc" in report and "videoworld" in report
    results = json.loads((runs / "report.json").read_text())
    assert results["offline"]["videoworld"]["positions"] > 0
    assert results["offline"]["videoworld"]["game_move_positions"] > 0
    assert results["arena"]["games"] > 0
    resigned = sum(results["arena"]["resignations"].values())
    assert f"{resigned} game{'s' if resigned != 1 else ''} ended by resignation" in report
    claim = results["claim"]  # VideoWorld minus video-only, over the same positions
    assert claim["positions"] == results["offline"]["video-only"]["positions"] > 0
    # paired over the same positions, the difference is that of the two agents' accuracies
    offline = results["offline"]
    gap = (
        offline["videoworld"]["best_action_acc_pct"] - offline["video-only"]["best_action_acc_pct"]
    )
    assert claim["diff_pct"] == pytest.approx(gap)
    # the same on the first proposals, before any retry (the figures of sessions before 39)
    first = offline["videoworld"]["best_action_first_pct"]
    assert results["claim_first"]["diff_pct"] == pytest.approx(
        first - offline["video-only"]["best_action_first_pct"]
    )
    assert "Best-Action Acc, first proposal %" in report and "On the first proposals" in report
    assert "## The central claim and the floors" in report
    idm = json.loads((runs / "idm" / "idm_metrics.json").read_text())["val"]
    assert 0.0 <= idm["move_accuracy_generated"] <= 1.0  # the IDM scored on the AR's own outputs


@pytest.mark.slow
@pytest.mark.gnugo
def test_tokenizer_quality_covers_the_whole_val_split(smoke_pipeline):
    """The fit's validations read ``limit_val_batches`` batches only; the quality JSON that
    ``make tokenizer`` writes after it measures best.ckpt on every val frame."""
    import yaml

    cfg = yaml.safe_load((ROOT / "configs/smoke/tokenizer.yaml").read_text())
    limit, data = cfg["trainer"]["limit_val_batches"], cfg["data"]["init_args"]
    frames = json.loads((smoke_pipeline["data"] / "frames/val/manifest.json").read_text())
    per_clip = data.get("frames_per_clip") or 1 + frames["H"]  # None: every frame of a clip
    clips = frames["num_samples"]
    assert clips > limit * data["batch_size"]  # else the limit would not cut the split
    quality = json.loads((smoke_pipeline["runs"] / "tokenizer/tokenizer_quality.json").read_text())
    assert quality["split"] == "val"
    assert quality["frames"] == clips * per_clip


@pytest.mark.slow
@pytest.mark.gnugo
def test_second_make_all_is_a_noop(smoke_pipeline):
    dry = subprocess.run(
        ["make", "--no-print-directory", "-n", "all", "TIER=smoke"],
        cwd=ROOT,
        env=smoke_pipeline["env"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert dry.returncode == 0, dry.stderr
    for command in ("videoworld fit", "videoworld predict", "videoworld test", "go_shards"):
        assert command not in dry.stdout, dry.stdout


@pytest.mark.slow
@pytest.mark.gnugo
def test_videoworld_gtp_engine_plays_gnugo_with_smoke_checkpoints(smoke_pipeline):
    """`videoworld gtp` with the smoke chain's checkpoints, driven over GTP against GNU Go 1."""
    import sys

    from videoworld.evaluate.arena import play_game

    runs = smoke_pipeline["runs"]
    engine = (
        f"{sys.executable} -m videoworld.cli gtp --config configs/smoke/eval.yaml "
        f"--ar-ckpt {runs / 'ar/checkpoints/best.ckpt'} "
        f"--idm-ckpt {runs / 'idm/checkpoints/best.ckpt'}"
    )
    ours = {"kind": "gtp", "command": engine, "name": "videoworld-gtp", "timeout": 120.0}
    result = play_game(ours, {"kind": "gtp", "level": 1, "seed": 0}, referee=None, max_moves=16)
    assert not result.void, result.reason
    assert len(result.moves) >= 4 and result.illegal_by is None


@pytest.mark.slow
@pytest.mark.gnugo
def test_branch_pools_the_top_codes_into_move_probabilities(smoke_pipeline):
    """``branch`` k on the smoke chain's checkpoints: the pooled moves are a distribution, and
    k = 1 is the greedy agent (its one branch is the greedy z^1, decoded greedily)."""
    import torch

    from videoworld.evaluate.agent import PASS, VideoWorldPlayer
    from videoworld.go.board import Board

    runs = smoke_pipeline["runs"]
    ckpts = dict(ar_ckpt=str(runs / "ar/checkpoints/best.ckpt"))
    ckpts.update(idm_ckpt=str(runs / "idm/checkpoints/best.ckpt"), config="configs/smoke/eval.yaml")
    board = Board(9)
    board.play((2, 2))
    board.play((6, 6))
    agents = {k: VideoWorldPlayer(**ckpts, branch=k).agent for k in (0, 1, 4)}
    frame = agents[0].render(board).expand(3, -1, -1, -1)
    out = {k: a.propose(frame) for k, a in agents.items()}
    assert out[4]["logits"].shape == (3, PASS + 1)
    torch.testing.assert_close(out[4]["logits"].exp().sum(-1), torch.ones(3))
    assert torch.equal(out[1]["logits"].argmax(-1), out[0]["logits"].argmax(-1))
    assert torch.equal(out[4]["next_frame"], out[0]["next_frame"])  # the top branch's frame
    move, stats = agents[4].choose(board)
    assert move is None or board.is_legal(move)


@pytest.mark.slow
@pytest.mark.gnugo
def test_symmetry_ensemble_does_not_depend_on_the_boards_orientation(smoke_pipeline):
    """``symmetries`` 8 on the smoke chain's checkpoints averages over the whole group of the
    board's symmetries, so turning the board first turns the move distribution with it (the
    unensembled smoke model does not have that property)."""
    import torch

    from videoworld.evaluate.agent import VideoWorldPlayer, symmetry_classes
    from videoworld.go.augment import symmetry_grid
    from videoworld.go.board import Board

    runs = smoke_pipeline["runs"]
    ckpts = dict(ar_ckpt=str(runs / "ar/checkpoints/best.ckpt"), config="configs/smoke/eval.yaml")
    ckpts.update(idm_ckpt=str(runs / "idm/checkpoints/best.ckpt"), branch=2)
    board = Board(9)
    for move in [(2, 2), (6, 5), (2, 6)]:
        board.play(move)
    turned = Board.from_grid(symmetry_grid(board.grid, 1), to_move=board.to_move)
    for n in (1, 8):
        agent = VideoWorldPlayer(**ckpts, symmetries=n).agent
        here = agent.propose(agent.render(board))["logits"].exp()[0]
        there = agent.propose(agent.render(turned))["logits"].exp()[0]
        if n == 8:
            torch.testing.assert_close(there[symmetry_classes(1)], here, atol=1e-5, rtol=1e-4)
            move, _ = agent.choose(board)
            assert move is None or board.is_legal(move)
        else:  # the check above can fail: without the ensemble the orientation shows
            assert not torch.allclose(there[symmetry_classes(1)], here, atol=1e-3)


@pytest.mark.slow
@pytest.mark.gnugo
def test_eval_names_the_tokenizer_instead_of_the_ars_fit_time_path(smoke_pipeline, tmp_path):
    """An AR keeps its tokenizer's path as it was at fit time (often relative to where the fit
    ran); ``tokenizer_ckpt`` overrides it, and a missing one says which target to run."""
    import torch

    from videoworld.ar.load import load_ar
    from videoworld.evaluate.agent import VideoWorldPlayer
    from videoworld.go.board import Board

    runs = smoke_pipeline["runs"]
    tok = str(runs / "tokenizer/checkpoints/best.ckpt")
    ckpt = torch.load(runs / "ar/checkpoints/best.ckpt", map_location="cpu", weights_only=False)
    ckpt["hyper_parameters"]["tokenizer_ckpt"] = "runs/moved/tokenizer/best.ckpt"  # not here
    moved = tmp_path / "ar_moved.ckpt"
    torch.save(ckpt, moved)
    kw = dict(idm_ckpt=str(runs / "idm/checkpoints/best.ckpt"), config="configs/smoke/eval.yaml")
    with pytest.raises(FileNotFoundError):
        VideoWorldPlayer(ar_ckpt=str(moved), **kw)  # its own path: gone
    with pytest.raises(FileNotFoundError, match="make tokenizer"):
        load_ar(moved, tokenizer_ckpt=tmp_path / "none.ckpt")
    board = Board.from_moves([("b", (2, 2)), ("w", (6, 5))])
    named = VideoWorldPlayer(ar_ckpt=str(moved), tokenizer_ckpt=tok, **kw).agent
    own = VideoWorldPlayer(ar_ckpt=str(runs / "ar/checkpoints/best.ckpt"), **kw).agent
    assert named.ar.hparams.tokenizer_ckpt == tok
    frame = own.render(board)
    assert torch.equal(named.propose(frame)["logits"], own.propose(frame)["logits"])


@pytest.mark.slow
@pytest.mark.gnugo
def test_idm_generated_inputs_use_the_named_tokenizer(smoke_pipeline, tmp_path, monkeypatch):
    """The IDM's generated inputs read the boards with the tokenizer it names (session 24: fits
    run from another directory had loaded another run's tokenizer through the AR's relative
    path); an AR fitted now keeps its tokenizer's path absolute."""
    import torch

    from videoworld.ar.module import ARModule
    from videoworld.idm.data import IDMData
    from videoworld.idm.generated import GeneratedInputs

    runs, data = smoke_pipeline["runs"], smoke_pipeline["data"]
    tok = runs / "tokenizer/checkpoints/best.ckpt"
    ckpt = torch.load(runs / "ar/checkpoints/best.ckpt", map_location="cpu", weights_only=False)
    ckpt["hyper_parameters"]["tokenizer_ckpt"] = "runs/moved/tokenizer/best.ckpt"  # not here
    moved = tmp_path / "ar_moved.ckpt"
    torch.save(ckpt, moved)
    samples = list(IDMData(data_dir=data, domain="go", batch_size=4).dataset("val", False))[:4]
    keys, current = [s["__key__"] for s in samples], torch.stack([s["frames"][0] for s in samples])
    with pytest.raises(FileNotFoundError, match="make tokenizer"):
        GeneratedInputs(moved, tokenizer_ckpt=tmp_path / "none.ckpt")
    with pytest.raises(FileNotFoundError):
        GeneratedInputs(moved)(keys, current)  # its own relative path: gone
    named = GeneratedInputs(moved, tokenizer_ckpt=tok)(keys, current)
    own = GeneratedInputs(runs / "ar/checkpoints/best.ckpt")(keys, current)
    assert all(torch.equal(a, b) for a, b in zip(named, own))
    monkeypatch.chdir(tmp_path)
    ar = ARModule(tokenizer_ckpt="runs/go/tokenizer/best.ckpt")
    assert ar.hparams.tokenizer_ckpt == str(tmp_path / "runs/go/tokenizer/best.ckpt")


@pytest.mark.slow
@pytest.mark.gnugo
def test_idm_prefetch_equals_generating_in_the_steps(smoke_pipeline):
    """The IDM's fit generates the AR's inputs up front in large batches (``prefetch``); they
    equal what the steps would generate a few rows at a time, and are made once per sample."""
    from videoworld.idm.data import IDMData
    from videoworld.idm.generated import GeneratedInputs

    runs, data = smoke_pipeline["runs"], smoke_pipeline["data"]
    samples = list(IDMData(data_dir=data, domain="go", batch_size=4).dataset("val", False))[:6]
    keys = [s["__key__"] for s in samples]
    current = torch.stack([s["frames"][0] for s in samples])
    ar = runs / "ar" / "checkpoints" / "best.ckpt"
    ahead = GeneratedInputs(ar)
    assert ahead.prefetch(samples, batch_size=4) == 6
    assert ahead.prefetch(samples) == 0  # kept by sample key
    frames_a, codes_a = ahead(keys, current)
    frames_b, codes_b = GeneratedInputs(ar, batch_size=2)(keys, current)
    assert torch.equal(codes_a, codes_b)
    assert (frames_a.int() - frames_b.int()).abs().max() <= 1  # the decoder's batch rounding


@pytest.mark.slow
@pytest.mark.gnugo
def test_consistent_generated_target_drops_rows_whose_move_code_differs(smoke_pipeline):
    """``generated_target: consistent`` keeps a generated row in the IDM's loss only where the
    AR's z^1 is the true clip's; true rows always count, and ``label`` keeps every row."""
    import torch.nn.functional as F

    from videoworld.idm.data import IDMData
    from videoworld.idm.generated import consistent_rows
    from videoworld.idm.module import IDMModule

    runs, data = smoke_pipeline["runs"], smoke_pipeline["data"]
    batch = next(iter(IDMData(data_dir=data, domain="go", batch_size=8).val_dataloader()))
    ckpts = {
        "ar_ckpt": runs / "ar" / "checkpoints" / "best.ckpt",
        "ldm_ckpt": runs / "ldm" / "checkpoints" / "best.ckpt",
    }
    losses = {}
    for target in ("consistent", "label"):
        torch.manual_seed(0)
        idm = IDMModule(hidden=32, generated_fraction=0.5, generated_target=target, **ckpts)
        idm.setup("fit")  # the frozen AR as the source of generated inputs, the LDM's table
        idm.log = lambda *a, **k: None  # no Trainer here
        idm.eval()  # BatchNorm's running statistics: a row's output does not depend on the others
        if target == "consistent":  # one generated row made consistent, one not, by hand
            _, g_codes = idm._generated(batch["__key__"][:4], batch["frames"][:4, 0])
            vocab = idm.code_table.shape[0]
            batch["codes"][0, 0] = g_codes[0, 0]
            batch["codes"][1, 0] = (g_codes[1, 0] + 1) % vocab
            keep = torch.ones(8, dtype=torch.bool)
            keep[:4] = g_codes[:, 0] == batch["codes"][:4, 0]
            assert keep[0] and not keep[1]
            assert torch.equal(consistent_rows(idm._generated, batch, 4), keep)
        else:
            keep = torch.ones(8, dtype=torch.bool)
        with torch.no_grad():
            out, losses[target] = idm._outputs(batch, 4), idm.training_step(batch, 0)
        assert torch.allclose(losses[target], F.cross_entropy(out[keep], batch["move"][keep]))
    assert not torch.allclose(losses["consistent"], losses["label"])
    # every row generated and none consistent: the step is skipped, not a NaN loss
    idm.hparams.generated_fraction, idm.hparams.generated_target = 1.0, "consistent"
    _, g_codes = idm._generated(batch["__key__"], batch["frames"][:, 0])
    batch["codes"][:, 0] = (g_codes[:, 0] + 1) % idm.code_table.shape[0]
    with torch.no_grad():
        assert idm.training_step(batch, 0) is None


@pytest.mark.slow
@pytest.mark.gnugo
def test_likelihood_mover_scores_each_legal_move_by_the_ars_probability_of_its_code(
    smoke_pipeline,
):
    """``mover: likelihood`` on the smoke chain's AR and LDM: a legal move's score is the AR's
    log P(z^1) at the code the LDM gives the clip (x_t, frame after the move) — the same z^1 as
    the whole 1+H clip with that frame held (step 1 sees frames 0 and 1 only) — illegal moves
    score -inf, and ``first_legal`` says whether the AR's top code is a legal move's."""
    from einops import rearrange, repeat

    from videoworld.ar.generate import first_free_logprobs
    from videoworld.evaluate.agent import VideoWorldPlayer, move_to_class
    from videoworld.evaluate.likelihood import after_frames
    from videoworld.go.board import Board

    runs = smoke_pipeline["runs"]
    agent = VideoWorldPlayer(
        ar_ckpt=str(runs / "ar/checkpoints/best.ckpt"),
        ldm_ckpt=str(runs / "ldm/checkpoints/best.ckpt"),
        config="configs/smoke/eval.yaml",  # branch 2: the IDM mover's, ignored like symmetries
        mover="likelihood",
        symmetries=4,
    ).agent
    assert (agent.symmetries, agent.branch) == (1, 0)
    boards = [Board(9), Board(9)]
    for move in [(2, 2), (6, 6), (2, 6)]:
        boards[1].play(move)
    frames = torch.cat([agent.render(b) for b in boards])
    out = agent.propose(frames, boards=boards)
    assert out["logits"].shape == (2, 82) and out["next_frame"].shape == (2, 3, 64, 64)
    tokens = agent.tokenizer.encode(frames)
    prefix = agent.ar.layout.prefix(rearrange(tokens.long(), "b h w -> b (h w)"))
    logp = first_free_logprobs(agent.ar.net, prefix, agent.ar.template)[1]
    for i, board in enumerate(boards):
        moves, after = after_frames(board, 64)
        held = torch.cat(
            [
                repeat(frames[i], "c y x -> m 1 c y x", m=len(moves)),
                repeat(after, "m c y x -> m t c y x", t=agent.ldm.H),
            ],
            1,
        )
        z1 = agent.ldm.codes(held)[:, 0]
        assert torch.equal(out["scores"][i]["codes"], z1)
        legal = torch.tensor([move_to_class(m) for m in moves])
        torch.testing.assert_close(out["logits"][i, legal], logp[i, z1])
        illegal = torch.ones(82, dtype=torch.bool)
        illegal[legal] = False
        assert torch.isneginf(out["logits"][i, illegal]).all()
        assert bool(out["first_legal"][i]) == (int(logp[i].argmax()) in set(z1.tolist()))
    move, stats = agent.choose(boards[1])
    assert move is None or boards[1].is_legal(move)
    assert set(stats) >= {"first_try_illegal", "first_try_pass", "retries", "ms"}
