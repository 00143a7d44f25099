"""Tokenizer stage: shapes, FSQ round trip, overfitting, label-free data, quality metrics."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import yaml
from conftest import TINY_H, TINY_SIZE, repo_root

from videoworld.tokenizer.data import TokenizerData, flatten_clips
from videoworld.tokenizer.model import FrameTokenizer, TokenizerConfig
from videoworld.tokenizer.module import TokenizerModule
from videoworld.tokenizer.quality import BoardAgreement, codebook_stats, load_reader

TINY = dict(image_size=32, grid=8, levels=[8, 5, 5, 5], channels=8, channel_mult=[1, 2],
            norm_groups=4)  # fmt: skip


pytestmark = pytest.mark.usefixtures("one_thread")  # tests/conftest.py


TOY = dict(image_size=TINY_SIZE, grid=4, board_reader=None)  # 32 px toy clips, not Go renders


def smoke_model_args() -> dict:
    cfg = yaml.safe_load((repo_root() / "configs/smoke/tokenizer.yaml").read_text())
    return {**cfg["model"]["init_args"], **TOY}


def test_shapes_and_api():
    module = TokenizerModule(**TINY, board_reader=None).eval()
    frames = torch.randint(0, 256, (5, 3, 32, 32), dtype=torch.uint8)
    ids = module.encode(frames)
    assert ids.shape == (5, 8, 8) and ids.dtype == torch.long
    assert module.grid == (8, 8) and module.codebook_size == 1000
    assert 0 <= int(ids.min()) and int(ids.max()) < module.codebook_size
    out = module.decode(ids)
    assert out.shape == (5, 3, 32, 32) and out.dtype == torch.float32
    assert 0.0 <= float(out.min()) and float(out.max()) <= 1.0
    # uint8 and float-in-[0, 1] inputs give the same tokens
    assert torch.equal(module.encode(frames.float() / 255), ids)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(image_size=64, grid=6, channel_mult=[1, 2]), "power of two"),
        (dict(image_size=64, grid=8, channel_mult=[1, 2]), "needs 3 downsamples"),
    ],
)
def test_config_errors_say_what_to_do(kwargs, message):
    with pytest.raises(ValueError, match=message):
        TokenizerConfig(**kwargs)


def test_wrong_frame_size_is_reported():
    net = FrameTokenizer(TokenizerConfig(**TINY))
    with pytest.raises(ValueError, match="image_size"):
        net.encode(torch.zeros(1, 3, 64, 64))


def test_round_trip_decode_of_ids_equals_decoder_of_quantised_latents():
    torch.manual_seed(0)
    net = FrameTokenizer(TokenizerConfig(**TINY)).eval()
    x = torch.rand(4, 3, 32, 32) * 2 - 1
    with torch.no_grad():
        rec, zq, ids = net(x)
        assert torch.equal(net.fsq.codes_to_indices(zq.permute(0, 2, 3, 1)).long(), ids)
        assert torch.allclose(net.ids_to_latents(ids), zq, atol=1e-6)
        torch.testing.assert_close(net.decode(ids), net.decoder(zq), atol=1e-5, rtol=1e-5)
        torch.testing.assert_close(net.decode(ids), rec, atol=1e-5, rtol=1e-5)


def test_decode_rejects_foreign_ids():
    net = FrameTokenizer(TokenizerConfig(**TINY))
    with pytest.raises(ValueError, match="token ids must lie in"):
        net.decode(torch.full((1, 8, 8), 1000))


def test_data_is_label_free_and_yields_single_frames(frames_root):
    dm = TokenizerData(data_dir=frames_root / "go", batch_size=2, shuffle_buffer=4)
    assert dm.label_free and {m for ms in dm.sources.values() for m in ms} == {"frames.png"}
    batch = next(iter(dm.train_dataloader()))
    assert set(batch) <= {"frames", "__key__", "__shard__", "__index__", "__frame__"}
    assert batch["frames"].shape == (2 * (1 + TINY_H), 3, TINY_SIZE, TINY_SIZE)
    assert batch["frames"].dtype == torch.uint8
    val = next(iter(dm.val_dataloader()))
    assert val["frames"].ndim == 4
    clips = next(iter(dm.predict_dataloader()))
    assert clips["frames"].shape == (2, 1 + TINY_H, 3, TINY_SIZE, TINY_SIZE)
    first = TokenizerData(data_dir=frames_root / "go", batch_size=2, frames_per_clip=1)
    assert next(iter(first.val_dataloader()))["frames"].shape[0] == 2

    class Leaky(TokenizerData):
        sources = {"frames": ("frames.png", "meta.json")}

    with pytest.raises(ValueError, match="label-free"):
        Leaky(data_dir=frames_root / "go")


def test_flatten_clips_keeps_keys_in_frame_order():
    batch = {"frames": torch.arange(2 * 3).reshape(2, 3, 1, 1, 1), "__key__": ["a", "b"],
             "__index__": torch.tensor([0, 1])}  # fmt: skip
    out = flatten_clips(batch)
    assert out["frames"].flatten().tolist() == list(range(6))
    assert out["__key__"] == ["a"] * 3 + ["b"] * 3 and out["__frame__"].tolist() == [0, 1, 2] * 2


def test_smoke_config_overfits_one_batch(frames_root):
    """The smoke model on one batch of toy clips: the L1 loss must fall by >= 10x in 250 steps
    at the smoke config's learning rate (measured: 20x, 18x, 17x with seeds 0, 1, 2)."""
    torch.manual_seed(0)
    args = smoke_model_args()
    module = TokenizerModule(**args)
    dm = TokenizerData(data_dir=frames_root / "go", batch_size=2, shuffle_buffer=0)
    x = next(iter(dm.train_dataloader()))["frames"].float() / 255 * 2 - 1
    opt = torch.optim.AdamW(module.parameters(), lr=args["lr"])
    losses = []
    for _ in range(250):
        rec, _, _ = module.net(x)
        loss = module._recon(rec, x)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(loss.item())
    assert losses[0] / min(losses[-10:]) >= 10, (losses[0], losses[-10:])


def test_hard_pixel_term_ranks_a_lost_small_object_worse():
    """Two reconstructions with the same mean L1 error: the error spread over the frame, or
    concentrated on a 4x4 object (1.6% of a 32-px frame, like a block the decoder painted over).
    The plain loss cannot tell them apart; the hard-pixel term (worst 2% of each frame's
    pixels) makes the lost object cost more."""
    x = torch.zeros(2, 3, 32, 32)
    spread = x + 16 / 1024
    lost = x.clone()
    lost[:, :, 10:14, 20:24] = 1.0  # 16 of 1024 pixels wrong by 1.0: the same mean error
    plain = TokenizerModule(**{**TINY, "board_reader": None})
    hard = TokenizerModule(**{**TINY, "board_reader": None, "hard_weight": 1.0})
    assert plain._recon(lost, x).item() == pytest.approx(plain._recon(spread, x).item())
    # worst 2% = 20 pixels: 16 at 1.0 and 4 at 0 -> 0.8 on top of the mean 0.0156
    assert hard._recon(lost, x).item() == pytest.approx(0.015625 + 0.8, rel=1e-5)
    assert hard._recon(spread, x).item() == pytest.approx(2 * 16 / 1024, rel=1e-5)
    with pytest.raises(ValueError, match="hard_fraction"):
        TokenizerModule(**{**TINY, "board_reader": None, "hard_fraction": 0.0})


def test_codebook_stats():
    usage, ppl = codebook_stats(torch.tensor([5, 5, 0, 0]))
    assert usage == 0.5 and ppl == pytest.approx(2.0)
    assert codebook_stats(torch.zeros(3, dtype=torch.long)) == (0.0, 0.0)


def test_board_agreement_with_the_go_reader():
    render = pytest.importorskip("videoworld.go.render")
    reader = load_reader("videoworld.go.render:read_board")
    assert reader is not None
    rng = np.random.default_rng(0)
    grids = rng.integers(0, 3, size=(4, 9, 9))
    frames = torch.from_numpy(render.get_renderer(64, 9).render_many(grids))
    frames = frames.permute(0, 3, 1, 2).float() / 255
    metric = BoardAgreement(reader)
    metric.update(frames, frames)
    assert metric.result() == {"boards": 4, "board_accuracy": 1.0, "intersections": 324,
                               "intersection_accuracy": 1.0}  # fmt: skip
    wrong = frames.clone()
    wrong[0] = frames[1]  # a different board in place of board 0
    metric = BoardAgreement(reader)
    metric.update(frames, wrong)
    result = metric.result()
    assert result["board_accuracy"] == 0.75 and result["intersection_accuracy"] < 1.0


def test_missing_reader_is_skipped_with_a_warning():
    with pytest.warns(UserWarning, match="board reader"):
        assert load_reader("videoworld.no_such_module:read_board") is None
    assert BoardAgreement(None).result() is None


def test_go_symmetry_augmentation_keeps_boards_readable(tmp_path):
    """Rendered Go clips through ``go_symmetry``: every frame reads as a symmetry of a board of
    the data, and not all of them are the identity."""
    render = pytest.importorskip("videoworld.go.render")
    from einops import rearrange

    from videoworld.data import ShardSetWriter

    rng = np.random.default_rng(0)
    renderer = render.get_renderer(64, 9)
    grids = rng.integers(0, 3, size=(2, 2, 3, 9, 9))  # shards, clips, frames
    writer = ShardSetWriter(tmp_path / "go" / "frames" / "train", recipe="tests.go")
    for s in range(2):
        clips = [rearrange(renderer.render_many(g), "t h w c -> h (t w) c") for g in grids[s]]
        writer.write(
            s, [{"__key__": f"g{s:06d}_p{p:03d}", "frames.png": c} for p, c in enumerate(clips)]
        )
    writer.finish(source="tests", H=2, image_size=64)
    dm = TokenizerData(data_dir=tmp_path / "go", batch_size=4, shuffle_buffer=0, go_symmetry=True)
    batch = next(iter(dm.train_dataloader()))
    read = renderer.read_many(batch["frames"].permute(0, 2, 3, 1).numpy())
    from videoworld.go.augment import symmetry_grid

    truth = grids.reshape(-1, 9, 9)
    images = {symmetry_grid(t, k).tobytes() for t in truth for k in range(8)}
    assert all(b.astype(truth.dtype).tobytes() in images for b in read)  # a symmetry of a board
    assert {b.astype(truth.dtype).tobytes() for b in read} != {t.tobytes() for t in truth}


def test_adversarial_term_gives_each_network_only_its_own_gradients():
    """One optimiser, one backward: the discriminator's gradients are those of its hinge loss
    alone (the generator's GAN term must not train it)."""
    torch.manual_seed(0)
    module = TokenizerModule(**TINY, board_reader=None, adv_weight=0.5, disc_channels=8)
    batch = {"frames": torch.randint(0, 256, (4, 3, 32, 32), dtype=torch.uint8)}
    loss = module.training_step(batch, 0)
    loss.backward()
    disc_grads = [p.grad.clone() for p in module.disc.parameters()]
    assert all(p.grad is not None for p in module.net.decoder.parameters())
    module.zero_grad()
    x = batch["frames"].float() / 255 * 2 - 1
    rec = module.net(x)[0].detach()
    hinge = 0.5 * (torch.relu(1 - module.disc(x)).mean() + torch.relu(1 + module.disc(rec)).mean())
    hinge.backward()
    for got, want in zip(disc_grads, [p.grad for p in module.disc.parameters()]):
        torch.testing.assert_close(got, want)
