"""The robot IDM's action chunks (``chunk`` > 1): labels, outputs, loss, and the closed-loop
agent's temporal ensemble over them (the oracle's ACT-style execution)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from omegaconf import OmegaConf

from videoworld.idm.data import IDMData, action_label
from videoworld.idm.metrics import robot_loss
from videoworld.idm.module import IDMModule

SMOKE = "configs/robot/smoke"


pytestmark = pytest.mark.usefixtures("one_thread")  # tests/conftest.py


def test_labels_are_the_clips_first_actions():
    acts = np.arange(3 * 7, dtype=np.float32).reshape(3, 7)
    meta = {"actions": acts.tolist()}
    np.testing.assert_array_equal(action_label(meta), acts[0])
    np.testing.assert_array_equal(action_label(meta, 2), acts[:2])
    with pytest.raises(ValueError, match="use chunk <= H"):
        action_label(meta, 4)
    with pytest.raises(ValueError, match="domain 'robot' only"):
        IDMData(domain="go", chunk=2)


def test_chunked_idm_outputs_and_loss():
    torch.manual_seed(0)
    idm = IDMModule(domain="robot", stack_current=False, hidden=32, chunk=3).eval()
    frames, codes = torch.rand(4, 3, 32, 32), torch.randint(0, 64000, (4, 9))
    raw = idm(frames, codes)
    assert raw.shape == (4, 21)
    chunks = idm.predict_chunk(frames, codes)
    assert chunks.shape == (4, 3, 7)
    assert set(chunks[..., 6].unique().tolist()) <= {-1.0, 1.0}
    # the first 7 outputs are the next action: predict_action and the val metrics read them
    torch.testing.assert_close(idm.predict_action(frames, codes), chunks[:, 0])
    torch.testing.assert_close(chunks[..., :6], raw.reshape(4, 3, 7)[..., :6])
    target = torch.rand(4, 3, 7) * 2 - 1
    loss = idm._loss(raw, {"action": target})
    want = F.mse_loss(raw.reshape(4, 3, 7)[..., :6], target[..., :6])
    want = want + F.binary_cross_entropy_with_logits(
        raw.reshape(4, 3, 7)[..., 6], (target[..., 6] > 0).float()
    )
    torch.testing.assert_close(loss, want)
    with pytest.raises(ValueError, match="set data.init_args.chunk 3"):
        idm._loss(raw, {"action": target[:, 0]})
    with pytest.raises(ValueError, match="robot IDM only"):
        IDMModule(domain="go", chunk=2)


def test_one_action_loss_is_unchanged():
    """chunk 1 (the default) keeps the single-action loss: MSE on the six values + gripper BCE."""
    out, act = torch.randn(5, 7), torch.rand(5, 7) * 2 - 1
    want = F.mse_loss(out[:, :6], act[:, :6]) + F.binary_cross_entropy_with_logits(
        out[:, 6], (act[:, 6] > 0).float()
    )
    torch.testing.assert_close(robot_loss(out[:, None], act[:, None]), want)
    torch.testing.assert_close(robot_loss(out[:, None], act[:, None], "mse"), F.mse_loss(out, act))


def _agent(chunk: int, decay: float):
    """VideoWorld's robot agent on untrained smoke-size models: AR, tokenizer and IDM."""
    from videoworld.ar.module import ARModule
    from videoworld.evaluate.robot_agent import VideoWorldAgent
    from videoworld.tokenizer.module import TokenizerModule

    torch.manual_seed(0)
    ar = ARModule(**OmegaConf.to_container(OmegaConf.load(f"{SMOKE}/ar.yaml").model.init_args))
    tok = TokenizerModule(
        **OmegaConf.to_container(OmegaConf.load(f"{SMOKE}/tokenizer.yaml").model.init_args)
    ).eval()
    idm = IDMModule(
        domain="robot", fsq_levels=[8, 5, 5, 5], hidden=32, chunk=chunk, ensemble_decay=decay
    ).eval()
    return VideoWorldAgent(ar, idm, tokenizer=tok), idm


def test_agent_executes_the_temporal_ensemble_of_the_idm_chunks():
    """Each step the agent executes, per env, the decay-weighted mean of what its last ``chunk``
    IDM calls predicted for that step (the j-th newest call's row j), clamped, gripper signed."""
    from videoworld.ar.oracle import to_action
    from videoworld.evaluate.robot_agent import to_chw

    decay = 0.5
    agent, idm = _agent(chunk=3, decay=decay)
    rng = np.random.default_rng(0)
    instructions = ["open the drawer", "push the red block left"]
    obs = rng.integers(0, 256, (2, 32, 32, 3), dtype=np.uint8)
    agent.reset(obs, instructions, envs=[None, None], seeds=[0, 1])
    made: list[torch.Tensor] = []  # the IDM's chunks of each step, recomputed from its inputs
    for step in range(4):
        obs = rng.integers(0, 256, (2, 32, 32, 3), dtype=np.uint8)
        action = agent.act(obs, [0, 1])
        made.append(idm.predict_chunk(agent.last_pred, agent.codes[:, -1], to_chw(obs)))
        covering = [(j, made[step - j][:, j]) for j in range(min(step + 1, 3))]  # newest first
        w = [math.exp(-decay * (len(covering) - 1 - j)) for j, _ in covering]  # oldest: weight 1
        mean = sum(wj * row for wj, (_, row) in zip(w, covering)) / sum(w)
        torch.testing.assert_close(torch.from_numpy(action), to_action(mean))
    # a new episode starts without the old chunks
    agent.reset(obs, instructions, envs=[None, None], seeds=[0, 1])
    action = agent.act(obs, [0, 1])
    first = idm.predict_chunk(agent.last_pred, agent.codes[:, -1], to_chw(obs))[:, 0]
    torch.testing.assert_close(torch.from_numpy(action), to_action(first))


def test_agent_with_one_action_executes_it():
    from videoworld.evaluate.robot_agent import to_chw

    agent, idm = _agent(chunk=1, decay=0.01)
    obs = np.random.default_rng(1).integers(0, 256, (1, 32, 32, 3), dtype=np.uint8)
    agent.reset(obs, ["open the drawer"], envs=[None], seeds=[0])
    action = agent.act(obs, [0])
    want = idm.predict_action(agent.last_pred, agent.codes[:, -1], to_chw(obs))
    torch.testing.assert_close(torch.from_numpy(action), want)
