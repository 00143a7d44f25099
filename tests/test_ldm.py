"""LDM (supplement Alg. 1) invariants: exact causality, FSQ round trip, shapes for both domains,
overfitting one batch, the evidence accumulator, and the label-free data module."""

from __future__ import annotations

from itertools import islice

import numpy as np
import pytest
import torch
import yaml

from tests.conftest import TINY_H, TINY_SIZE, repo_root
from videoworld.ldm.data import LDMData
from videoworld.ldm.evidence import REGION_NAMES, Evidence, move_region
from videoworld.ldm.model import LatentDynamicsModel, change_weighted_mse
from videoworld.ldm.module import LDMModule, warmup_decay


def smoke_model_args() -> dict:
    cfg = yaml.safe_load((repo_root() / "configs/smoke/ldm.yaml").read_text())
    return dict(cfg["model"]["init_args"])


def tiny_model(H: int = 3, image_size: int = 32, **kw) -> LatentDynamicsModel:
    args = dict(
        H=H,
        image_size=image_size,
        patch=4,
        channels=(8, 16),
        levels=(5, 5, 3),
        heads=2,
        mid_dilations=(1, 2),
    )
    torch.manual_seed(0)
    return LatentDynamicsModel(**{**args, **kw}).eval()


@pytest.mark.parametrize(
    "kw",
    [
        {"decoder_pe": False},
        {"decoder_pe": True},
        {"decoder_pe": True, "change_values": True, "code_gain": 3.0},
        {"decoder_pe": True, "change_values": True, "code_batchnorm": True},
        {"change_values": True, "code_batchnorm": True, "change_reference": "previous"},
        {"change_values": True, "value_pe": True, "code_map": True, "first_frame_skip": True},
        {"change_values": True, "change_reference": "previous", "change_only": True},
        {"change_values": True, "code_batchnorm": True, "fsq_batchnorm": True},
    ],
)
def test_query_h_never_sees_frames_after_h(kw):
    """z^h (before and after FSQ) is bit-identical when frames h+1..H change; z^{h+1} is not."""
    model = tiny_model(**kw)
    torch.manual_seed(1)
    video = torch.rand(2, 1 + model.H, 3, 32, 32) * 2 - 1
    with torch.no_grad():
        z, _ = model.encode(video)
        for h in range(1, model.H + 1):  # z[:, h-1] is z^h, which may see frames 0..h
            changed = video.clone()
            changed[:, h + 1 :] = torch.rand_like(changed[:, h + 1 :]) * 2 - 1
            changed[:, h + 1 :, :, :4] = 1.0  # large change in a corner too
            z2, _ = model.encode(changed)
            assert torch.equal(z2[:, :h], z[:, :h]), f"z^1..z^{h} moved when frames > {h} changed"
            if h < model.H:
                assert not torch.equal(z2[:, h], z[:, h]), f"z^{h + 1} should see frame {h + 1}"
            assert torch.equal(model.quantize(z2)[1][:, :h], model.quantize(z)[1][:, :h])


def test_code_batchnorm_statistics_never_mix_steps():
    """In training mode too, the per-step BatchNorm of z^h uses statistics of step h only."""
    model = tiny_model(change_values=True, code_batchnorm=True).train()
    torch.manual_seed(3)
    video = torch.rand(4, 1 + model.H, 3, 32, 32) * 2 - 1
    with torch.no_grad():
        z, _ = model.encode(video)
        changed = video.clone()
        changed[:, 2:] = torch.rand_like(changed[:, 2:]) * 2 - 1
        z2, _ = model.encode(changed)
    assert torch.equal(z2[:, :1], z[:, :1])
    assert not torch.equal(z2[:, 1], z[:, 1])


def test_fsq_batchnorm_statistics_never_mix_steps():
    """The BatchNorm between FSQ's project_in and its bound keeps each step's statistics."""
    model = tiny_model(fsq_batchnorm=True).train()
    torch.manual_seed(5)
    z = torch.randn(6, model.H, 16)
    with torch.no_grad():
        ids = model.quantize(z)[1]
        z2 = z.clone()
        z2[:, 1:] = torch.randn_like(z2[:, 1:]) * 5
        ids2 = model.quantize(z2)[1]
    assert torch.equal(ids2[:, 0], ids[:, 0])
    assert model.fsq_bn.running_mean.abs().sum() > 0  # statistics did update in training mode


def test_encoder_features_of_frame_k_ignore_later_frames():
    model = tiny_model()
    torch.manual_seed(2)
    video = torch.rand(2, 1 + model.H, 3, 32, 32) * 2 - 1
    with torch.no_grad():
        _, f = model.encode(video)
        for k in range(model.H):
            changed = video.clone()
            changed[:, k + 1 :] = -video[:, k + 1 :]
            _, f2 = model.encode(changed)
            assert torch.equal(f2[:, :, : k + 1], f[:, :, : k + 1]), (
                f"features of frames 0..{k} moved"
            )
            assert not torch.equal(f2[:, :, k + 1], f[:, :, k + 1])


@pytest.mark.parametrize(
    "kw",
    [
        {},
        {"temporal_cumsum": True, "first_frame_skip": True, "code_map": True, "mid_dilations": ()},
        {"decoder_pe": True, "temporal_cumsum": True},
    ],
)
def test_decoder_is_causal_in_time(kw):
    """Reconstructed frame k depends on the first frame and codes z^1..z^k only."""
    model = tiny_model(**kw)
    torch.manual_seed(3)
    for p in model.decoder.parameters():  # zero-initialised layers would hide a leak
        torch.nn.init.normal_(p, std=0.2)
    first_f = torch.randn(2, 16, 1, 4, 4)
    first = torch.rand(2, 3, 32, 32) * 2 - 1
    zq = torch.randn(2, model.H, 16)
    with torch.no_grad():
        rec = model.decode(zq, first_f[:, :, 0], first)
        for k in range(model.H):
            z2 = zq.clone()
            z2[:, k:] = torch.randn_like(z2[:, k:])  # codes z^{k+1}.. change
            rec2 = model.decode(z2, first_f[:, :, 0], first)
            assert torch.equal(rec2[:, : k + 1], rec[:, : k + 1])
            assert not torch.equal(rec2[:, k + 1], rec[:, k + 1]), (
                f"frame {k + 1} ignores z^{k + 1}"
            )


def test_code_table_is_causal_and_needs_the_ids():
    """With ``code_table`` frame k still depends on codes 1..k only, and an id alone (same code
    vector) changes the frame it belongs to."""
    kw = {"temporal_cumsum": True, "first_frame_skip": True, "code_map": True}
    model = tiny_model(**kw, code_table=True)
    assert model.decoder.code_table.num_embeddings == model.num_codes
    torch.manual_seed(4)
    for p in model.decoder.parameters():
        torch.nn.init.normal_(p, std=0.2)
    first_f, first = torch.randn(2, 16, 4, 4), torch.rand(2, 3, 32, 32) * 2 - 1
    zq = torch.randn(2, model.H, 16)
    ids = torch.randint(0, model.num_codes, (2, model.H))
    with torch.no_grad():
        rec = model.decode(zq, first_f, first, ids)
        for k in range(model.H):
            ids2 = ids.clone()
            ids2[:, k] = (ids[:, k] + 1) % model.num_codes
            rec2 = model.decode(zq, first_f, first, ids2)
            assert torch.equal(rec2[:, : k + 1], rec[:, : k + 1])
            assert not torch.equal(rec2[:, k + 1], rec[:, k + 1]), f"frame {k + 1} ignores id {k}"
    with pytest.raises(ValueError, match="pass the code ids"):
        model.decode(zq, first_f, first)
    with pytest.raises(ValueError, match="set code_map: true"):
        tiny_model(code_table=True)


def test_code_table_learning_rate_group():
    module = LDMModule(
        **{**smoke_model_args(), "lr": 1e-3},
        code_map=True,
        code_table=True,
        code_table_lr_scale=10.0,
        fused_adamw=True,
    )
    opt = module.configure_optimizers()["optimizer"]
    assert opt.defaults["fused"] is True
    groups = opt.param_groups
    table = module.model.decoder.code_table.weight
    (tg,) = [g for g in groups if any(p is table for p in g["params"])]
    assert len(tg["params"]) == 1 and tg["weight_decay"] == 0.0
    assert tg["initial_lr"] == pytest.approx(1e-2)
    others = [p for g in groups if g is not tg for p in g["params"]]
    assert len(others) == len(list(module.parameters())) - 1


def test_first_frame_skip_draws_changes_on_the_first_frame():
    """At initialisation (zero last layer) every reconstructed frame is the first frame."""
    model = tiny_model(temporal_cumsum=True, first_frame_skip=True, code_map=True)
    video = torch.rand(2, 1 + model.H, 3, 32, 32) * 2 - 1
    with torch.no_grad():
        recon, _, _ = model(video)
    torch.testing.assert_close(recon, video[:, :1].expand_as(recon))
    with pytest.raises(ValueError, match="pass first_frame"):
        model.decode(torch.zeros(1, model.H, 16), torch.zeros(1, 16, 4, 4))


@pytest.mark.parametrize("kw", [{}, {"fsq_batchnorm": True}])
def test_code_ids_in_range_and_round_trip_through_fsq(kw):
    model = tiny_model(**kw)
    video = torch.rand(4, 1 + model.H, 3, 32, 32) * 2 - 1
    with torch.no_grad():
        z, _ = model.encode(video)
        zq, ids = model.quantize(z)
        assert ids.dtype == torch.long and ids.shape == (4, model.H)
        assert int(ids.min()) >= 0 and int(ids.max()) < model.num_codes == 5 * 5 * 3
        torch.testing.assert_close(
            model.fsq.indices_to_codes(ids), zq
        )  # eval output == decode(ids)
        vectors = model.ids_to_codes(ids)
        assert vectors.shape == (4, model.H, 3) and float(vectors.abs().max()) <= 1.0
        assert torch.equal(model.fsq.codes_to_indices(vectors).long(), ids)
        every = torch.arange(model.num_codes)
        assert torch.equal(model.fsq.codes_to_indices(model.ids_to_codes(every)).long(), every)


@pytest.mark.parametrize("domain,H,size", [("go", 5, 64), ("robot", 9, 64)])
def test_shapes_for_both_domains(domain, H, size):
    args = {
        k: v
        for k, v in smoke_model_args().items()
        if k in ("patch", "channels", "levels", "kt", "heads")
    }
    module = LDMModule(**args, H=H, image_size=size, mid_dilations=[1, 2], board_reader=None).eval()
    frames = torch.randint(0, 256, (2, 1 + H, 3, size, size), dtype=torch.uint8)
    ids = module.codes(frames)
    assert ids.shape == (2, H) and ids.dtype == torch.long and module.H == H
    assert module.ids_to_codes(ids).shape == (2, H, len(args["levels"]))
    rec = module.reconstruct(frames[:, 0], ids)
    assert rec.shape == (2, 1 + H, 3, size, size) and rec.dtype == torch.uint8
    assert module.num_codes == int(np.prod(args["levels"]))
    pred = module.predict_step({"frames": frames}, 0)["codes.npy"]
    assert pred.dtype == np.int16 and pred.shape == (2, H)
    with pytest.raises(ValueError, match="1\\+H"):
        module.codes(torch.zeros(1, 2 + H, 3, size, size, dtype=torch.uint8))


@pytest.mark.parametrize("table", [False, True])
def test_reconstruct_matches_the_full_forward_pass(table):
    """The decoder from the first frame alone (causality) gives the training-time reconstruction."""
    extra = {"code_map": True, "code_table": True} if table else {}
    module = LDMModule(**{**smoke_model_args(), "board_reader": None, **extra}).eval()
    if table:  # a non-zero table, so that reconstruct() must look the ids up to match
        torch.nn.init.normal_(module.model.decoder.code_table.weight, std=0.5)
    frames = torch.randint(0, 256, (2, 1 + module.H, 3, TINY_SIZE, TINY_SIZE), dtype=torch.uint8)
    with torch.no_grad():
        recon, _, ids = module.model(frames.float() / 127.5 - 1)
    assert torch.equal(module.codes(frames), ids)
    rec = module.reconstruct(frames[:, 0], ids)
    assert (rec.int() - ((recon.clamp(-1, 1) + 1) * 127.5).round().int()).abs().max() <= 1


def test_paper_levels_export_fits_uint16():
    module = LDMModule(
        H=1,
        image_size=32,
        patch=4,
        channels=[16],
        levels=[8, 8, 8, 5, 5, 5],
        heads=2,
        mid_dilations=[1],
        board_reader=None,
    )
    assert module.num_codes == 64000 and module.codes_dtype == np.uint16


def test_smoke_config_overfits_one_batch(frames_root):
    """The smoke model on one batch of 4 toy clips: the MSE must fall by >= 10x in 40 steps
    (measured: ~30x)."""
    torch.manual_seed(0)
    module = LDMModule(**smoke_model_args())
    dm = LDMData(data_dir=frames_root / "go", batch_size=4)
    frames = torch.stack([s["frames"] for s in islice(dm.dataset("train", train=False), 4)])
    opt = torch.optim.AdamW(module.parameters(), lr=3e-3)
    losses = []
    for _ in range(40):
        loss = module.loss(frames)[0]
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss))
    assert losses[-1] < losses[0] / 10, f"MSE fell only from {losses[0]:.4f} to {losses[-1]:.4f}"


def test_data_module_is_label_free_and_yields_only_frames(frames_root):
    dm = LDMData(data_dir=frames_root / "go", batch_size=2)
    assert LDMData.label_free and LDMData.sources == {"frames": ("frames.png",)}
    sample = next(iter(dm.dataset("val", train=False)))
    assert {k for k in sample if not k.startswith("__")} == {"frames"}
    assert sample["frames"].dtype == torch.uint8
    assert sample["frames"].shape == (1 + TINY_H, 3, TINY_SIZE, TINY_SIZE)
    assert dm.recipe_H("val") == TINY_H
    dm.check_clip(TINY_H, TINY_SIZE, "val")
    with pytest.raises(ValueError, match="H=5 but the clips .* have H=2"):
        dm.check_clip(5, TINY_SIZE, "val")
    with pytest.raises(ValueError, match="image_size=64"):
        dm.check_clip(TINY_H, 64, "val")


def test_evidence_with_a_board_reader():
    """A fake reader (the board is the sign of the mean of each 4x4 cell): a perfect
    reconstruction reads 100%, the copy-first-frame baseline ratio is 0, regions are found."""

    def reader(frame: np.ndarray) -> np.ndarray:
        g = frame.reshape(2, frame.shape[0] // 2, 2, frame.shape[1] // 2, 3).mean((1, 3, 4))
        return (g > 127).astype(np.int8)

    H = 2
    frames = torch.zeros(3, 1 + H, 3, 8, 8, dtype=torch.uint8)
    frames[:, 1:, :, :4, :4] = 255  # frame 1 adds a stone in grid cell (0, 0)
    frames[:, 2:, :, 4:, 4:] = 255
    ev = Evidence(H, num_codes=10, reader=reader)
    ids = torch.tensor([[1, 2], [1, 3], [1, 3]])
    ev.update(frames, frames.float() / 127.5 - 1, ids, torch.randn(3, H, 4))
    out = ev.summary()
    assert out["next_board"]["accuracy"] == 1.0 and out["mse_ratio"] == 0.0
    assert out["code_usage"]["distinct_per_step"] == [1, 2]
    labels, _ = ev.point_labels()
    assert labels == [REGION_NAMES[0]] * 3
    xy, vectors, _ = ev.projection()
    assert xy.shape == (H, 3, 2) and vectors.shape == (H, 3, 4)


def test_move_region_names():
    before = np.zeros((9, 9), np.int8)
    after = before.copy()
    after[8, 8] = 1
    assert REGION_NAMES[move_region(before, after)] == "upper-right"
    assert REGION_NAMES[move_region(before, before)] == "pass"
    after[0, 0] = 2
    assert REGION_NAMES[move_region(before, after)] == "other"


def test_lr_schedule_warms_up_then_decays():
    f = [warmup_decay(s, warm=10, total=100, min_ratio=0.1) for s in range(100)]
    assert f[0] == pytest.approx(0.1) and f[9] == pytest.approx(1.0)
    assert all(a >= b for a, b in zip(f[10:], f[11:])) and f[-1] == pytest.approx(0.109, abs=1e-3)


def test_bad_sizes_fail_clearly():
    with pytest.raises(ValueError, match="not divisible"):
        LatentDynamicsModel(image_size=30, patch=4)
    with pytest.raises(ValueError, match="temporal reach"):
        LatentDynamicsModel(H=9, channels=(32,), mid_dilations=(1,))
    with pytest.raises(ValueError, match="change_reference"):
        LatentDynamicsModel(change_values=True, change_reference="last")


def test_change_weighted_mse_counts_changed_pixels_more():
    """Weight 0 is the paper's MSE; a weight > 0 puts more of the loss on pixels that differ from
    the first frame (an error there costs more than the same error on a static pixel)."""
    torch.manual_seed(0)
    x = torch.rand(2, 3, 3, 8, 8)
    recon = x + 0.1 * torch.randn_like(x)
    assert torch.allclose(
        change_weighted_mse(recon, x, 0.0), torch.nn.functional.mse_loss(recon, x)
    )
    x = torch.zeros(1, 2, 3, 4, 4)
    x[:, 1, :, 0, 0] = 1.0  # one pixel changes between frame 0 and frame 1
    on_change, elsewhere = x.clone(), x.clone()
    on_change[:, 1, :, 0, 0] -= 0.5
    elsewhere[:, 1, :, 3, 3] += 0.5
    assert torch.isclose(
        change_weighted_mse(on_change, x, 0.0), change_weighted_mse(elsewhere, x, 0.0)
    )
    assert change_weighted_mse(on_change, x, 10.0) > 5 * change_weighted_mse(elsewhere, x, 10.0)


def test_quantize_is_fp32_under_bf16_autocast():
    """bf16-mixed fits must not move the codes: FSQ's projection runs in fp32 under autocast."""
    model = tiny_model(change_values=True, code_batchnorm=True, fsq_batchnorm=True)
    z = torch.randn(64, model.H, model.qformer.queries.shape[1]) * 3
    with torch.no_grad():
        zq, ids = model.quantize(z)
        with torch.autocast("cpu", dtype=torch.bfloat16):
            zq_bf16, ids_bf16 = model.quantize(z)
    assert zq_bf16.dtype == torch.float32 and torch.equal(ids_bf16, ids)
    torch.testing.assert_close(zq_bf16, zq)


def test_bf16_fit_with_fused_adamw_clips_the_gradients(frames_root, monkeypatch):
    """Lightning's mixed-precision plugin refuses to clip for a fused optimiser; bf16-mixed has no
    loss scaler, so the LDM clips as in fp32 (the clipped norm is at most gradient_clip_val)."""
    import lightning as L

    from videoworld.ldm import module as ldm_module

    norms = []
    clip = ldm_module.Precision.clip_gradients

    def spy(plugin, optimizer, clip_val, algorithm):
        clip(plugin, optimizer, clip_val, algorithm)
        grads = [p.grad for g in optimizer.param_groups for p in g["params"] if p.grad is not None]
        norms.append(float(torch.linalg.vector_norm(torch.stack([g.norm() for g in grads]))))

    monkeypatch.setattr(ldm_module.Precision, "clip_gradients", staticmethod(spy))
    module = LDMModule(**{**smoke_model_args(), "board_reader": None, "fused_adamw": True})
    trainer = L.Trainer(
        accelerator="cpu",
        precision="bf16-mixed",
        max_steps=2,
        gradient_clip_val=1e-3,
        logger=False,
        enable_checkpointing=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        limit_val_batches=0,
    )
    trainer.fit(module, datamodule=LDMData(data_dir=frames_root / "go", batch_size=2))
    assert trainer.global_step == 2 and len(norms) == 2
    assert max(norms) <= 1e-3 * 1.01


def test_codes_are_fp32_under_autocast():
    """The exports run under the fit's precision; the eval's video-only agent codes clips in fp32:
    both must take the same path (the encoder in fp32: a bf16 one flips ~1% of a trained LDM's
    ids), whichever autocast is on."""
    module = LDMModule(**{**smoke_model_args(), "board_reader": None}).eval()
    frames = torch.randint(0, 256, (8, 1 + module.H, 3, TINY_SIZE, TINY_SIZE), dtype=torch.uint8)
    dtypes = []
    module.model.encoder.register_forward_hook(lambda m, i, out: dtypes.append(out.dtype))
    ids = module.codes(frames)
    with torch.autocast("cpu", dtype=torch.bfloat16):
        assert torch.equal(module.codes(frames), ids)
        exported = module.predict_step({"frames": frames}, 0)["codes.npy"]
    assert torch.equal(torch.from_numpy(exported).long(), ids)
    assert dtypes == [torch.float32] * 3
