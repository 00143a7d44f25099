"""AR transformer invariants: causal mask, KV cache == full recompute, constrained decoding, the
sequence layouts, and overfitting one batch (plain nn.Module and the module's loss, no trainer)."""

from __future__ import annotations

import pytest
import torch
import torch.nn.functional as F

import videoworld.ar.generate as generate_module
from videoworld.ar.config import LayoutConfig, OptimConfig
from videoworld.ar.generate import (
    Sampling,
    _greedy,
    _greedy_run,
    branch_first_free,
    generate,
    generate_branched,
)
from videoworld.ar.model import Transformer, TransformerConfig
from videoworld.ar.module import ARModule
from videoworld.ar.vocab import (
    ACT_END,
    ACT_START,
    CODE,
    FRAME,
    IM_END,
    IM_START,
    INSTR,
    NUM_SPECIALS,
    SPECIAL,
    GoLayout,
    RobotLayout,
    Vocab,
    WordVocab,
)

TINY = TransformerConfig(d_model=32, n_layers=2, n_heads=2, max_seq_len=128)


pytestmark = pytest.mark.usefixtures("one_thread")  # tests/conftest.py


def _net(vocab_size: int = 60, num_words: int = 0) -> Transformer:
    torch.manual_seed(0)
    return Transformer(TINY, vocab_size, num_words, INSTR).eval()


def test_causal_mask_later_tokens_do_not_change_earlier_logits():
    net = _net()
    ids = torch.randint(0, 60, (2, 20))
    changed = ids.clone()
    changed[:, 12:] = torch.randint(0, 60, (2, 8))
    with torch.no_grad():
        a, b = net.logits(net(ids)), net.logits(net(changed))
    torch.testing.assert_close(a[:, :12], b[:, :12])
    assert not torch.allclose(a[:, 12:], b[:, 12:])


def test_cpu_bf16_attention_is_causal_and_matches_the_fp32_kernel():
    """``cpu_attention: bf16`` (explicit matmuls under bf16 autocast) against the default fp32
    flash kernel on the same weights: causal, and equal up to bf16 rounding, gradients too."""
    torch.manual_seed(0)
    nets = {
        mode: Transformer(
            TransformerConfig(
                d_model=32, n_layers=2, n_heads=2, max_seq_len=64, cpu_attention=mode
            ),
            60,
        )
        for mode in ("fp32", "bf16")
    }
    nets["bf16"].load_state_dict(nets["fp32"].state_dict())
    ids = torch.randint(0, 60, (3, 30))
    out, grads = {}, {}
    for mode, net in nets.items():
        with torch.autocast("cpu", dtype=torch.bfloat16):
            logits = net.logits(net(ids)).float()
        logits.square().mean().backward()
        out[mode], grads[mode] = logits.detach(), net.blocks[0].attn.qkv.weight.grad
    assert not torch.equal(out["bf16"], out["fp32"])  # another kernel ran: bf16 rounding differs
    torch.testing.assert_close(out["bf16"], out["fp32"], atol=0.05, rtol=0.05)
    cos = F.cosine_similarity(grads["bf16"].flatten(), grads["fp32"].flatten(), dim=0)
    assert cos > 0.99, cos
    changed = ids.clone()
    changed[:, 20:] = (changed[:, 20:] + 1) % 60
    with torch.no_grad(), torch.autocast("cpu", dtype=torch.bfloat16):
        a, b = (nets["bf16"].logits(nets["bf16"](x)) for x in (ids, changed))
    assert torch.equal(a[:, :20], b[:, :20])
    assert not torch.equal(a[:, 20:], b[:, 20:])
    with pytest.raises(ValueError, match="cpu_attention='fp16' is not known"):
        Transformer(TransformerConfig(d_model=32, n_heads=2, cpu_attention="fp16"), 60)


def test_kv_cache_logits_equal_full_recompute():
    net = _net()
    ids = torch.randint(0, 60, (3, 24))
    with torch.no_grad():
        full = net.logits(net(ids))
        cache = net.new_cache()
        parts = [net(ids[:, :10], cache=cache)]  # prefill
        parts += [net(ids[:, i : i + 1], cache=cache) for i in range(10, 16)]  # one at a time
        parts.append(net(ids[:, 16:], cache=cache))  # a block after a cached prefix
        cached = net.logits(torch.cat(parts, dim=1))
    torch.testing.assert_close(cached, full, atol=1e-5, rtol=1e-4)


def test_generate_with_cache_equals_recompute():
    vocab = Vocab(frame_vocab=20, code_vocab=10)
    layout = GoLayout(vocab, H=3, tokens_per_frame=4, predict="codes+video")
    net = _net(vocab.size)
    prefix = layout.prefix(torch.randint(0, 20, (4, 2, 2)).flatten(1))
    a = generate(net, prefix, layout.template(), use_cache=True)
    b = generate(net, prefix, layout.template(), use_cache=False)
    assert torch.equal(a, b)


def _greedy_go_batch(rows: int):
    """A tiny Go layout and net, ``rows`` random boards x_t and their greedy generation."""
    vocab = Vocab(frame_vocab=20, code_vocab=10)
    layout = GoLayout(vocab, H=3, tokens_per_frame=16, predict="codes+video")
    net = _net(vocab.size)
    xt = torch.randint(0, 20, (rows, 4, 4))
    prefix = layout.prefix(xt.flatten(1))
    template = layout.template()
    return layout, net, xt, prefix, template, generate(net, prefix, template)


def _other_frame_id(ids: torch.Tensor) -> torch.Tensor:
    """A different frame id of the 20 in ``_greedy_go_batch``'s vocabulary."""
    return (ids - NUM_SPECIALS + 1) % 20 + NUM_SPECIALS


def test_speculative_greedy_equals_greedy():
    """Checking a draft in blocks (with cache rollback) returns exactly the greedy ids, whether
    the draft is x_t (the Go guess), the answer itself, partly wrong, or empty; a right draft
    needs fewer forward calls than slots."""
    layout, net, xt, prefix, template, plain = _greedy_go_batch(3)
    wrong = plain.clone()
    wrong[0, 9], wrong[2, 14] = -1, _other_frame_id(wrong[2, 14])
    calls = []
    net.register_forward_hook(lambda *_: calls.append(1))
    for draft in (layout.draft(xt), plain, wrong, torch.full_like(plain, -1)):
        calls.clear()
        assert torch.equal(generate(net, prefix, template, draft=draft), plain)
        if draft is plain:
            assert len(calls) < len(template) // 2, f"{len(calls)} calls for a right draft"


def test_greedy_run_equals_greedy_slot_by_slot():
    """The drafted decoder's batched head (one product per run of slots with the same range)
    gives each slot the id :func:`_greedy` gives it alone, over the whole Go template: codes,
    frame tokens and the forced specials between them."""
    _, net, _, _, template, _ = _greedy_go_batch(4)
    hidden = torch.randn(4, len(template) + 1, TINY.d_model)  # position k scored for slot k
    slots = list(template)
    kinds = {(s.forced is None, s.lo, s.hi) for s in slots}
    assert len(kinds) >= 3, "the template should mix forced slots and two id ranges"
    ids = _greedy_run(net, hidden, slots)
    one = torch.stack([_greedy(net, hidden[:, k], s) for k, s in enumerate(slots)], 1)
    assert torch.equal(ids, one)


def test_branch_first_free_enumerates_the_top_codes():
    """Branching on z^1: the k most likely code ids (within the code range) in order, with their
    log-probabilities; branch 0 continued greedily is the greedy output."""
    vocab = Vocab(frame_vocab=20, code_vocab=10)
    layout = GoLayout(vocab, H=3, tokens_per_frame=4, predict="codes+video")
    net = _net(vocab.size)
    boards = torch.randint(0, 20, (3, 4))
    prefix = layout.prefix(boards)
    template = layout.template()
    head, logp, filled = branch_first_free(net, prefix, template, k=4)
    assert head.shape == (12, filled) and filled == 2 and logp.shape == (3, 4)
    assert (head[:, 0] == ACT_START).all()
    with torch.no_grad():
        ctx = torch.cat([prefix, torch.full((3, 1), ACT_START)], 1)
        ref = torch.log_softmax(net.logits(net(ctx)[:, -1], *vocab.range(CODE)).float(), -1)
    top = ref.topk(4, -1)
    assert torch.equal(head[:, 1].view(3, 4), top.indices + vocab.code_offset)
    torch.testing.assert_close(logp, top.values)
    assert (logp[:, :-1] >= logp[:, 1:]).all()
    rest = generate(net, torch.cat([prefix.repeat_interleave(4, 0), head], 1), template[filled:])
    branched = torch.cat([head, rest], 1).view(3, 4, -1)
    assert torch.equal(branched[:, 0], generate(net, prefix, template))
    with pytest.raises(ValueError, match="branch k must be in 1..10"):
        branch_first_free(net, prefix, template, k=11)

    # the branches sharing one pass over the prefix: its cache repeated per branch gives the
    # ids of the branches fed their own copy of the prefix, greedy and checked alike
    cache = net.new_cache()
    shared_head, shared_logp, _ = branch_first_free(net, prefix, template, k=4, cache=cache)
    assert torch.equal(shared_head, head) and torch.equal(shared_logp, logp)
    assert cache.pos == prefix.shape[1] + filled - 1 and cache.k[0].shape[0] == 12
    draft = layout.draft(boards.view(3, 2, 2))  # x_t's tokens checked as the next frame's
    for use_cache, guess in ((True, None), (True, draft), (False, None)):
        ids, ids_logp = generate_branched(net, prefix, template, 4, use_cache, guess)
        assert torch.equal(ids, torch.cat([head, rest], 1)) and torch.equal(ids_logp, logp)
    with pytest.raises(ValueError, match="use_cache=False"):
        generate(net, head[:, -1:], template[filled:], use_cache=False, cache=net.new_cache())


@pytest.mark.parametrize(
    "sampling", [Sampling(), Sampling(temperature=2.0), Sampling(temperature=1.5, top_k=3)]
)
def test_constrained_decoding_stays_in_range(sampling):
    vocab = Vocab(frame_vocab=20, code_vocab=10)
    layout = GoLayout(vocab, H=3, tokens_per_frame=4, predict="codes+video")
    net = _net(vocab.size)
    with torch.no_grad():  # make the unconstrained argmax a special id everywhere
        net.embed.weight[:NUM_SPECIALS] *= 50
    prefix = layout.prefix(torch.randint(0, 20, (64, 4)))
    out = generate(
        net, prefix, layout.template(), sampling, generator=torch.Generator().manual_seed(0)
    )
    kinds = layout.kinds[layout.prefix_len :]
    forced = torch.tensor([ACT_START, ACT_END, IM_START, IM_END])
    assert torch.equal(out[:, kinds == SPECIAL][0], forced)
    assert torch.equal(vocab.kind_of(out), kinds.expand_as(out))
    frames, codes = out[:, kinds == FRAME], out[:, kinds == CODE]
    assert frames.min() >= vocab.frame_offset and frames.max() < vocab.code_offset
    assert codes.min() >= vocab.code_offset and codes.max() < vocab.size
    if sampling.temperature > 0:
        assert len(codes.unique()) > 1  # really sampling


def test_go_layout_sequence_and_loss_mask():
    vocab = Vocab(frame_vocab=20, code_vocab=10)
    tokens, codes = torch.randint(0, 20, (2, 3, 2, 2)), torch.randint(0, 10, (2, 2))
    full = GoLayout(vocab, H=2, tokens_per_frame=4, predict="codes+video")
    ids = full.build(tokens.flatten(2), codes)
    assert ids.shape == (2, full.seq_len) and full.seq_len == 6 + 4 + 6
    assert ids[0, :6].tolist() == [
        IM_START,
        *(tokens[0, 0].flatten() + vocab.frame_offset).tolist(),
        IM_END,
    ]
    assert ids[0, 6:10].tolist() == [ACT_START, *(codes[0] + vocab.code_offset).tolist(), ACT_END]
    mask = full.loss_mask()
    assert not mask[:5].any() and mask[5:].all()  # no loss on the first image
    assert GoLayout(vocab, 2, 4, "codes").seq_len == 10  # stops after <act_end>
    video = GoLayout(Vocab(20, 0), 2, 4, "video")
    assert video.seq_len == 12 and video.build(tokens.flatten(2)).max() < video.vocab.size == 27


def test_robot_layout_instruction_history_and_generation():
    vocab = Vocab(frame_vocab=20, code_vocab=10)
    layout = RobotLayout(vocab, H=2, tokens_per_frame=4, steps=3, predict="codes+video")
    tokens, codes = torch.randint(0, 20, (2, 3, 4)), torch.randint(0, 10, (2, 3, 2))
    ids = layout.build(tokens, codes)
    assert ids.shape == (2, 3 * 11) and (ids[:, ::11] == INSTR).all()
    mask = layout.loss_mask()
    assert not mask[: layout.prefix_len - 1].any()
    assert not mask[(ids[0, 1:] == INSTR)].any()  # <instr> is never a target
    assert not RobotLayout(vocab, 2, 4, 3, "codes").loss_mask()[layout.kinds[1:] == FRAME].any()

    words = WordVocab.build(["push the red block", "open the drawer"])
    assert words.encode(["push the blue drawer"])[0, :4].tolist() == [
        words.index["push"],
        words.index["the"],
        WordVocab.UNK,
        words.index["drawer"],
    ]
    net = _net(vocab.size, num_words=len(words))
    a = net(ids, words=words.encode(["push the red block"] * 2))
    b = net(ids, words=words.encode(["open the drawer"] * 2))
    assert not torch.allclose(a, b)  # the instruction reaches the model

    prefix = layout.prefix(tokens[:, :2], codes[:, :1])
    assert torch.equal(prefix, ids[:, : 11 + layout.prefix_len])
    out = generate(net, prefix, layout.template(), words=words.encode(["open the drawer"] * 2))
    res = layout.split_generated(out)
    assert res["codes"].shape == (2, 2) and res["next_tokens"].shape == (2, 4)
    assert (
        res["codes"].max() < 10 and res["next_tokens"].max() < 20 and res["next_tokens"].min() >= 0
    )


def test_robot_module_trains_and_generates_on_synthetic_steps():
    layout = LayoutConfig(
        domain="robot",
        frame_vocab=30,
        code_vocab=12,
        H=2,
        grid=(2, 2),
        cameras=2,
        steps=3,
        words=("open", "the", "drawer", "push"),
    )
    module = ARModule(model=TINY, layout=layout, optim=OptimConfig(lr=1e-3, warmup_steps=1))
    batch = {
        "tokens": torch.randint(0, 30, (4, 3, 2, 2, 2)),
        "codes": torch.randint(0, 12, (4, 3, 2)),
        "instruction": ["open the drawer", "push it", "open", "the drawer"],
    }
    loss, logs = module.loss(batch)
    loss.backward()
    assert torch.isfinite(loss) and module.net.instr.weight.grad.abs().sum() > 0
    assert {"acc_code_h1", "acc_code_h2"} <= logs.keys()  # per code step, averaged over the K steps
    per_h = torch.stack([logs["acc_code_h1"], logs["acc_code_h2"]])
    assert torch.isclose(per_h.mean(), logs["acc_code"])
    with pytest.raises(ValueError, match="data.init_args.steps to 3"):
        module.loss(dict(batch, tokens=torch.randint(0, 30, (4, 4, 2, 2, 2))))
    out = module.generate_step(batch["tokens"][:, :2], batch["codes"][:, :1], batch["instruction"])
    assert out["codes"].shape == (4, 2) and out["next_tokens"].shape == (4, 8)
    plain = module.generate_step(
        batch["tokens"][:, :2], batch["codes"][:, :1], batch["instruction"], speculative=False
    )
    assert all(torch.equal(out[k], plain[k]) for k in ("codes", "next_tokens"))
    # a K-step history would generate past the positions of a K-step training sequence
    with pytest.raises(ValueError, match="at most 2 steps"):
        module.generate_step(batch["tokens"], batch["codes"][:, :2], batch["instruction"])
    # the guess fills exactly the next image's frame slots, with the last image's ids
    last = batch["tokens"][:, 1].flatten(1)
    draft = module.layout.draft(last)
    lay = module.layout
    kinds = lay.kinds[lay.prefix_len : lay.prefix_len + lay.step_len]
    assert torch.equal(draft >= 0, (kinds == FRAME).expand_as(draft))
    assert torch.equal(draft[:, kinds == FRAME], last + module.vocab.frame_offset)


@pytest.mark.parametrize("constrained", [True, False])
def test_overfit_one_batch(constrained):
    """40 AdamW steps on one batch: the loss must fall by a factor of at least 10."""
    torch.manual_seed(0)
    layout = LayoutConfig(frame_vocab=30, code_vocab=10, H=2, grid=(2, 2))
    module = ARModule(
        model=TransformerConfig(d_model=32, n_layers=2, n_heads=2, max_seq_len=32),
        layout=layout,
        constrained_loss=constrained,
    )
    batch = {"tokens": torch.randint(0, 30, (4, 3, 2, 2)), "codes": torch.randint(0, 10, (4, 2))}
    opt = torch.optim.AdamW(module.parameters(), lr=1e-2)
    first = None
    for _ in range(40):
        loss, logs = module.loss(batch)
        first = first if first is not None else loss.item()
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert loss.item() < first / 10, (first, loss.item())
    assert logs["acc_frame"] > 0.95 and logs["acc_code"] > 0.95
    out = module.generate_move(batch["tokens"][:, 0])  # greedy decoding reproduces the batch
    assert (out["codes"] == batch["codes"]).float().mean() > 0.9
    assert (out["next_tokens"] == batch["tokens"][:, 1]).float().mean() > 0.9


def test_module_errors_name_the_fix():
    with pytest.raises(ValueError, match="predict: video"):
        ARModule(model=TINY, ldm="none")
    module = ARModule(
        model=TINY, layout=LayoutConfig(frame_vocab=10, code_vocab=10, H=2, grid=(2, 2))
    )
    with pytest.raises(ValueError, match="frame_vocab"):
        module.loss(
            {"tokens": torch.full((1, 3, 2, 2), 10), "codes": torch.zeros(1, 2, dtype=torch.long)}
        )
    with pytest.raises(ValueError, match="layout.H"):
        module.loss(
            {
                "tokens": torch.zeros(1, 3, 2, 2, dtype=torch.long),
                "codes": torch.zeros(1, 5, dtype=torch.long),
            }
        )
    lazy = ARModule(model=TINY, tokenizer_ckpt="/nonexistent/best.ckpt")  # builds without it
    with pytest.raises(FileNotFoundError, match="make tokenizer"):
        lazy.setup("fit")


def test_load_ar_names_the_make_target_of_what_is_missing(tmp_path):
    """The shared AR loader (IDM's generated inputs, both evals) says which target writes the
    missing checkpoint, the tokenizer's for the AR's domain, and the caller's other way out."""
    from videoworld.ar.load import load_ar

    missing = tmp_path / "ar.ckpt"
    with pytest.raises(FileNotFoundError, match=r"run 'make ar DOMAIN=robot' first \(or skip\)"):
        load_ar(missing, "ar", "robot", hint="or skip")
    missing.write_bytes(b"")  # the AR is there; its tokenizer is checked before anything loads
    with pytest.raises(FileNotFoundError, match="none.ckpt not found: run 'make tokenizer DOMAIN"):
        load_ar(missing, "ar_video_only", "robot", tmp_path / "none.ckpt")
    with pytest.raises(FileNotFoundError, match="run 'make tokenizer' first"):
        load_ar(missing, tokenizer_ckpt=tmp_path / "none.ckpt")
    with pytest.raises(FileNotFoundError, match=r"run 'make ar_oracle DOMAIN=robot' first"):
        load_ar(tmp_path / "gone.ckpt", "ar_oracle", "robot")


def test_optimiser_warms_up_decays_and_spares_vectors_from_weight_decay():
    net = _net()
    o = OptimConfig(lr=1.0, weight_decay=0.1, warmup_steps=10, min_lr_ratio=0.1)
    built = o.optimizers(list(net.parameters()), max_steps=110)
    opt, sched = built["optimizer"], built["lr_scheduler"]["scheduler"]
    decayed, spared = opt.param_groups
    assert decayed["weight_decay"] == 0.1 and spared["weight_decay"] == 0.0
    assert all(p.dim() >= 2 for p in decayed["params"]) and spared["params"]
    assert all(p.dim() < 2 for p in spared["params"])
    factor = [sched.lr_lambdas[0](s) for s in range(120)]
    assert factor[0] == pytest.approx(0.1) and factor[9] == pytest.approx(1.0)
    assert all(a >= b for a, b in zip(factor[10:], factor[11:]))
    assert factor[110] == pytest.approx(0.1) and factor[119] == pytest.approx(0.1)


@pytest.mark.parametrize("block", [10_000, 4])
def test_speculative_mends_rows_that_disagree_at_different_slots_together(block, monkeypatch):
    """A batch whose rows each miss the draft at a different slot: each row's own first
    disagreement is mended in the same forward call, so it takes a few calls, not one per row
    (the cut at the batch's first disagreement alone would need one call per row). With short
    blocks (``DRAFT_BLOCK``) no call feeds more than a block, and the ids stay the same."""
    monkeypatch.setattr(generate_module, "DRAFT_BLOCK", block)
    layout, net, xt, prefix, template, plain = _greedy_go_batch(8)
    draft = plain.clone()
    frame_slots = (layout.draft(xt)[0] >= 0).nonzero().squeeze(1)
    for row in range(8):  # row r's guess is wrong at frame slot 2r only
        s = int(frame_slots[2 * row])
        draft[row, s] = _other_frame_id(draft[row, s])
    fed = []
    net.register_forward_hook(lambda _, args, __: fed.append(args[0].shape[1]))
    assert torch.equal(generate(net, prefix, template, draft=draft), plain)
    assert max(fed[1:]) <= block, f"a call after the prefix fed {max(fed[1:])} slots"
    # the prefix, one call per block, and 4 mends for the 8 rows (a cut per row would need 8)
    blocks = -(-len(template) // block)
    most = 1 + blocks + 4 if blocks > 1 else 4
    assert len(fed) <= most, f"{len(fed)} forward calls for 8 rows wrong at 8 slots"
