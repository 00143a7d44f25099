"""The action-supervised oracle of the robot table (issue 10): its chunked head, the temporal
ensemble of the closed loop, its optional robot state and target actions, its frame-id code
vectors, and the actions its data reads. Unit tests on the smoke tier's oracle config; the oracle
runs end to end in ``tests/test_robot_loop.py``."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from videoworld.ar.robot_data import OracleRobotData

SMOKE = Path(__file__).resolve().parents[1] / "configs" / "robot" / "smoke"


def test_temporal_ensemble_weighs_the_chunks_that_cover_now():
    """ACT's ensemble: the chunk made j steps ago contributes its row j, oldest weighted most."""
    import torch

    from videoworld.evaluate.robot_agent import temporal_ensemble

    chunks = [torch.full((3, 7), 0.0), torch.full((3, 7), 1.0), torch.full((3, 7), 2.0)]
    chunks[0][2], chunks[1][1], chunks[2][0] = 10.0, 20.0, 30.0  # the rows that cover now
    assert torch.allclose(temporal_ensemble(chunks, 0.0), torch.full((7,), 20.0))
    w = torch.exp(-torch.tensor([0.0, 1.0, 2.0]))
    want = (w * torch.tensor([10.0, 20.0, 30.0])).sum() / w.sum()
    assert torch.allclose(temporal_ensemble(chunks, 1.0), want.expand(7))
    assert torch.equal(temporal_ensemble(chunks[2:], 5.0), chunks[2][0])  # one chunk: its first


def test_oracle_chunk_shapes_and_a_mismatched_batch():
    import torch

    from videoworld.ar.oracle import OracleModule

    init = yaml.safe_load((SMOKE / "ar_oracle.yaml").read_text())["model"]["init_args"]
    oracle = OracleModule(**{**init, "chunk": 2, "proprio": False})
    tokens = torch.randint(0, 1000, (3, 2, 4, 4))
    assert oracle(tokens, ["open the drawer"] * 3).shape == (3, 2, 2, 7)
    assert oracle.predict_chunk(tokens, ["open the drawer"] * 3).shape == (3, 2, 7)
    action = oracle.predict_action(tokens, ["open the drawer"] * 3)
    assert action.shape == (3, 7) and set(action[:, 6].tolist()) <= {-1.0, 1.0}
    batch = {"tokens": tokens, "instruction": ["open"] * 3, "actions": torch.zeros(3, 2, 2, 7)}
    assert torch.isfinite(oracle.loss(batch)[0])
    with pytest.raises(ValueError, match="set data.init_args.chunk"):
        oracle.loss({**batch, "actions": torch.zeros(3, 2, 7)})


def test_oracle_proprio_is_causal_and_required():
    """With ``proprio`` the robot state of step k changes the outputs of steps >= k only, the
    Euler angles' +-pi jump does not change the features, and a batch without it is refused."""
    import math

    import torch
    import yaml

    from videoworld.ar.oracle import OracleModule
    from videoworld.envs.proprio import proprio_features

    init = yaml.safe_load((SMOKE / "ar_oracle.yaml").read_text())["model"]["init_args"]
    oracle = OracleModule(**{**init, "chunk": 2, "proprio": True}).eval()
    tokens, words = torch.randint(0, 1000, (3, 2, 4, 4)), ["open the drawer"] * 3
    state = torch.rand(3, 2, 15)
    out = oracle(tokens, words, state)
    later = state.clone()
    later[:, 1] += 1.0
    moved = oracle(tokens, words, later)
    assert torch.equal(moved[:, 0], out[:, 0]) and not torch.allclose(moved[:, 1], out[:, 1])
    flipped = state.clone()
    flipped[..., 3] = math.pi
    other = flipped.clone()
    other[..., 3] = -math.pi
    torch.testing.assert_close(proprio_features(flipped), proprio_features(other))
    with pytest.raises(ValueError, match="pass robot_obs"):
        oracle(tokens, words)
    with pytest.raises(ValueError, match="expected CALVIN's 15"):
        proprio_features(torch.zeros(3, 2, 14))


def test_oracle_current_state_only_ignores_the_state_history():
    """With ``proprio_history: false`` only the last step's state is read: earlier states change
    nothing (no previous action to copy off them), the last state changes the last output."""
    import torch
    import yaml

    from videoworld.ar.oracle import OracleModule

    init = yaml.safe_load((SMOKE / "ar_oracle.yaml").read_text())["model"]["init_args"]
    oracle = OracleModule(**{**init, "proprio": True, "proprio_history": False}).eval()
    tokens, words = torch.randint(0, 1000, (3, 2, 4, 4)), ["open the drawer"] * 3
    state = torch.rand(3, 2, 15)
    out = oracle(tokens, words, state)
    earlier, last = state.clone(), state.clone()
    earlier[:, 0] += 1.0
    last[:, 1] += 1.0
    assert torch.equal(oracle(tokens, words, earlier), out)
    moved = oracle(tokens, words, last)
    assert torch.equal(moved[:, 0], out[:, 0]) and not torch.allclose(moved[:, 1], out[:, 1])


def test_append_step_repeats_finished_envs_and_keeps_the_last_steps():
    """The agents' per-env histories (tokens, codes, robot states) share one step function."""
    import torch

    from videoworld.evaluate.robot_agent import append_step

    h = append_step(None, torch.tensor([[1.0], [2.0]]), [0, 2], envs=3, keep=2)
    assert h.tolist() == [[[1.0]], [[0.0]], [[2.0]]]  # env 1 not started: zeros
    h = append_step(h, torch.tensor([[5.0]]), [2], envs=3, keep=2)
    assert h.tolist() == [[[1.0], [1.0]], [[0.0], [0.0]], [[2.0], [5.0]]]  # finished: repeated
    h = append_step(h, torch.tensor([[7.0]]), [2], envs=3, keep=2)
    assert h[2].tolist() == [[5.0], [7.0]] and h.shape == (3, 2, 1)  # only the last 2 kept


def test_target_oracle_steps_towards_its_target_at_most_2_cm():
    """A ``target`` oracle's xyz (TCP targets) become the env's relative step towards them."""
    import numpy as np

    from videoworld.envs.tabletop import TabletopEnv, target_to_unit
    from videoworld.evaluate.robot_agent import OracleAgent

    env = TabletopEnv(task="open_drawer", cameras=())
    env.reset(seed=0)
    start = env.target_pos.copy()
    goal = target_to_unit(start + np.array([0.005, -0.05, 0.0]))[None]
    step = OracleAgent.towards([env], goal)
    np.testing.assert_allclose(step, [[0.25, -1.0, 0.0]], atol=1e-9)
    env.step(np.concatenate([step[0], [0, 0, 0, 1]]).astype(np.float32))
    np.testing.assert_allclose(env.target_pos - start, [0.005, -0.02, 0.0], atol=1e-6)
    env.close()


def test_oracle_code_embedding_adds_the_fsq_vectors_of_frame_ids_only():
    """``code_levels``: frame positions get a linear map of their id's FSQ code vector (the
    tokenizer's implicit codebook); with that map at zero the oracle is the plain one."""
    import torch
    from vector_quantize_pytorch import FSQ

    from videoworld.ar.oracle import OracleModule
    from videoworld.ar.vocab import FRAME

    init = yaml.safe_load((SMOKE / "ar_oracle.yaml").read_text())["model"]["init_args"]
    init = {**init, "chunk": 2, "proprio": False}
    torch.manual_seed(0)
    coded = OracleModule(**init, code_levels=[8, 5, 5, 5]).eval()
    plain = OracleModule(**init).eval()
    plain.load_state_dict(coded.state_dict(), strict=False)
    torch.testing.assert_close(
        coded.code_table, FSQ(levels=[8, 5, 5, 5]).indices_to_codes(torch.arange(1000))
    )
    tokens = torch.randint(0, 1000, (3, 2, 4, 4))
    instr = ["open the drawer"] * 3
    with torch.no_grad():
        torch.nn.init.zeros_(coded.code_proj.weight)
        torch.nn.init.zeros_(coded.code_proj.bias)
        torch.testing.assert_close(coded(tokens, instr), plain(tokens, instr))
        coded.code_proj.bias.fill_(1.0)  # the added input is then 1 at frame positions, else 0
        seen = {}
        coded.net.register_forward_pre_hook(
            lambda mod, args, kwargs: seen.update(ids=args[0], extra=kwargs["extra"]),
            with_kwargs=True,
        )
        assert not torch.allclose(coded(tokens, instr), plain(tokens, instr))
        lo, hi = coded.vocab.range(FRAME)
        frame = (seen["ids"] >= lo) & (seen["ids"] < hi)
        assert frame.sum() == 3 * 2 * 16  # every frame token of the 2 steps, nothing else
        torch.testing.assert_close(seen["extra"], frame[..., None].float().expand_as(seen["extra"]))
    with pytest.raises(ValueError, match="use the tokenizer's levels"):
        OracleModule(**init, code_levels=[8, 8])


def test_oracle_data_reads_the_experts_actions_where_a_push_changed_the_executed_ones(tmp_path):
    """Under the recipe's ``perturb`` the clips hold the executed ``actions`` and the expert's
    ``expert_actions``; the oracle's labels are the expert's (the executed ones without them)."""
    import io

    import numpy as np

    def part(t: int, meta: dict) -> dict:
        buf = io.BytesIO()
        np.save(buf, np.zeros((1, 4, 4), np.int64))
        return {
            "__key__": f"e000000_t{t:04d}",
            "__shard__": "shard-000000.tar",
            "__index__": t,
            "tokens.npy": buf.getvalue(),
            "meta.json": json.dumps(meta).encode(),
        }

    executed, expert = [[1.0] * 6 + [1.0]] * 2, [[-0.5] * 6 + [1.0]] * 2
    data = OracleRobotData(data_dir=tmp_path, steps=2, chunk=2)
    window = {"__key__": "e000000_t0000", "__shard__": "s", "__index__": 0}
    pushed = [part(t, {"actions": executed, "expert_actions": expert}) for t in (0, 1)]
    out = data._decode_window({**window, "parts": pushed}, {0: "press the button"}, "train")
    assert out["actions"].tolist() == [expert, expert]
    before = [part(t, {"actions": executed}) for t in (0, 1)]  # data from before the field
    out = data._decode_window({**window, "parts": before}, {0: "press the button"}, "train")
    assert out["actions"].tolist() == [executed, executed]
