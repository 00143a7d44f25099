"""IDM model (supplement A): ResNet-18 trunk size, shapes of both heads, code table, Go reader."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from videoworld.idm.data import action_label, move_label
from videoworld.idm.generated import still_rows, swapped_code_rows
from videoworld.idm.model import InverseDynamicsModel, ResNet18Trunk, fsq_code_table
from videoworld.idm.module import IDMModule
from videoworld.idm.reader import UNREADABLE, move_from_grids

LEVELS = [8, 8, 8, 5, 5, 5]


pytestmark = pytest.mark.usefixtures("one_thread")  # tests/conftest.py


def n_params(module: torch.nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())


def test_trunk_has_the_standard_resnet18_parameter_count():
    # torchvision resnet18: 11,689,512 parameters, minus the 512x1000 + 1000 classifier.
    assert n_params(ResNet18Trunk(3)) == 11_176_512
    # stacking the current frame adds only the stem's extra input channels (3 x 64 x 7 x 7)
    assert n_params(ResNet18Trunk(6)) == 11_176_512 + 3 * 64 * 7 * 7


def test_model_rows_and_pooling():
    model = InverseDynamicsModel(in_channels=3, code_dim=6, out_dim=7, hidden=32).eval()
    frames, codes = torch.randn(2, 3, 32, 32), torch.randn(2, 5, 6)
    out = model(frames, codes)
    assert out.shape == (2, 7)
    # the output is the mean over the H+1 rows of the head MLP (supplement A)
    rows = torch.cat([model.trunk(frames)[:, None], model.code_mlp(codes)], 1)
    torch.testing.assert_close(out, model.head(rows).mean(1))


@pytest.mark.parametrize("H", [1, 2, 5])
def test_go_predict_move_shapes(H):
    idm = IDMModule(domain="go", input_size=32, hidden=32).eval()
    nxt = torch.randint(0, 256, (3, 3, 40, 40), dtype=torch.uint8)
    cur = torch.randint(0, 256, (3, 3, 40, 40), dtype=torch.uint8)
    ids = torch.randint(0, 64000, (3, H))
    logits = idm.predict_move(nxt, ids, cur)
    assert logits.shape == (3, 82)
    # float frames in [0, 1] are the same input as uint8
    torch.testing.assert_close(idm.predict_move(nxt / 255.0, ids, cur / 255.0), logits)
    with pytest.raises(ValueError, match="current_frame"):
        idm.predict_move(nxt, ids)
    with pytest.raises(ValueError, match="outside the codebook"):
        idm.predict_move(nxt, ids + 64000, cur)


def test_robot_predict_action_shapes():
    idm = IDMModule(domain="robot", stack_current=False, hidden=32).eval()
    act = idm.predict_action(torch.rand(4, 3, 32, 32), torch.randint(0, 64000, (4, 9)))
    assert act.shape == (4, 7)
    assert set(act[:, 6].tolist()) <= {-1.0, 1.0}
    with pytest.raises(ValueError, match="robot"):
        idm.predict_move(torch.rand(4, 3, 32, 32), torch.randint(0, 64000, (4, 9)))
    assert n_params(idm.model.trunk) == 11_176_512


def test_robot_proprio_reads_the_state():
    """With ``proprio`` the robot state is an input (it moves the action) and is required."""
    idm = IDMModule(domain="robot", stack_current=False, hidden=32, proprio=True).eval()
    frames, ids = torch.rand(4, 3, 32, 32), torch.randint(0, 64000, (4, 9))
    state = torch.rand(4, 15)
    act = idm(frames, ids, robot_obs=state)
    assert act.shape == (4, 7)
    assert not torch.allclose(idm(frames, ids, robot_obs=state + 0.5), act)
    with pytest.raises(ValueError, match="pass robot_obs"):
        idm.predict_action(frames, ids)
    with pytest.raises(ValueError, match="robot IDM"):
        IDMModule(domain="go", proprio=True)


def test_score_gives_the_metrics_of_any_inputs():
    """``score`` against targets built from the IDM's own predictions, so the answers are known:
    two of four Go moves changed -> accuracy 0.5; robot offsets of 0.1 / 0.3 on x -> its MSE
    (0.01 + 0.09) / 2, other dims 0, one of two grippers flipped -> accuracy 0.5."""
    go = IDMModule(domain="go", input_size=32, hidden=32).eval()
    nxt, cur = torch.rand(4, 3, 32, 32), torch.rand(4, 3, 32, 32)
    ids = torch.randint(0, 64000, (4, 5))
    move = go.predict_move(nxt, ids, cur).argmax(-1)
    target = move.clone()
    target[2:] = (target[2:] + 1) % 82
    assert go.score(nxt, ids, target, cur) == {"move_accuracy": 0.5}

    robot = IDMModule(domain="robot", stack_current=False, hidden=32).eval()
    frames, codes = torch.rand(2, 3, 32, 32), torch.randint(0, 64000, (2, 9))
    act = robot.predict_action(frames, codes)
    target = act.clone()
    target[:, 0] += torch.tensor([0.1, 0.3])
    target[1, 6] = -target[1, 6]
    scores = robot.score(frames, codes, target)
    assert set(scores) == {f"mse_{n}" for n in ("x", "y", "z", "roll", "pitch", "yaw")} | {
        "gripper_accuracy"
    }
    assert scores["mse_x"] == pytest.approx(0.05, abs=1e-6)
    assert scores["mse_y"] == scores["mse_yaw"] == 0.0
    assert scores["gripper_accuracy"] == 0.5


def test_code_table_matches_vector_quantize_pytorch_fsq():
    from vector_quantize_pytorch import FSQ

    table = fsq_code_table(LEVELS)
    assert table.shape == (64000, 6)
    ids = torch.arange(0, 64000, 37)
    torch.testing.assert_close(FSQ(LEVELS).indices_to_codes(ids), table[ids])


def test_missing_ldm_checkpoint_says_what_to_run(tmp_path):
    with pytest.raises(FileNotFoundError, match="make ldm"):
        IDMModule(ldm_ckpt=tmp_path / "nope.ckpt", hidden=32).setup("fit")


def test_generated_inputs_fail_clearly(tmp_path):
    """A missing AR checkpoint names its make target (Go and robot); the fraction must be a
    share, and the target of generated rows a known one."""
    with pytest.raises(FileNotFoundError, match="make ar"):
        IDMModule(ar_ckpt=tmp_path / "nope.ckpt", hidden=32).setup("fit")
    from videoworld.idm.generated import RobotGeneratedInputs

    with pytest.raises(FileNotFoundError, match="make ar DOMAIN=robot"):
        RobotGeneratedInputs(tmp_path / "nope.ckpt", tmp_path)
    with pytest.raises(ValueError, match="IDM data module"):
        IDMModule(domain="robot", ar_ckpt=tmp_path / "ar.ckpt", hidden=32).setup("fit")
    with pytest.raises(ValueError, match="generated_fraction"):
        IDMModule(generated_fraction=1.5, hidden=32)
    with pytest.raises(ValueError, match="'label' or 'consistent', got 'true'"):
        IDMModule(generated_target="true", hidden=32)
    with pytest.raises(ValueError, match="use 'label' for the robot"):
        IDMModule(domain="robot", generated_target="consistent", hidden=32)


def test_still_rows_teach_an_unchanged_frame_to_read_as_a_pass():
    """``still_fraction``: the last rows of a training batch get x_{t+1} := x_t and the pass
    label, codes kept; the batch given is left as it was, and the training loss is the loss on
    the changed batch."""
    g = torch.Generator().manual_seed(0)
    frames = torch.randint(0, 256, (4, 2, 3, 32, 32), dtype=torch.uint8, generator=g)
    codes = torch.randint(0, 64000, (4, 5), generator=g)
    batch = {"frames": frames.clone(), "move": torch.tensor([3, 5, 7, 9]), "codes": codes}
    still = still_rows(batch, 2, 81)
    assert torch.equal(still["frames"][2:, 1], frames[2:, 0])
    assert torch.equal(still["frames"][:2], frames[:2])
    assert torch.equal(still["frames"][:, 0], frames[:, 0])
    assert still["move"].tolist() == [3, 5, 81, 81]
    assert torch.equal(still["codes"], codes)
    assert torch.equal(batch["frames"], frames) and batch["move"].tolist() == [3, 5, 7, 9]
    torch.manual_seed(0)
    idm = IDMModule(domain="go", input_size=32, hidden=32, still_fraction=0.5)
    loss = idm.training_step(batch, 0)
    torch.testing.assert_close(loss, F.cross_entropy(idm._outputs(still), still["move"]))
    assert not torch.allclose(loss, F.cross_entropy(idm._outputs(batch), batch["move"]))
    with pytest.raises(ValueError, match="still_fraction=1.5 must be in"):
        IDMModule(still_fraction=1.5, hidden=32)
    with pytest.raises(ValueError, match="for the Go IDM"):
        IDMModule(domain="robot", still_fraction=0.25, hidden=32)


def test_swapped_code_rows_keep_the_frames_move_under_another_clips_codes():
    """``swap_codes_fraction``: rows after the generated ones take the codes of the row before
    (rolled by one), frames and moves kept; with still rows too, the two take separate rows,
    and the training loss is the loss on the changed batch."""
    g = torch.Generator().manual_seed(0)
    frames = torch.randint(0, 256, (4, 2, 3, 32, 32), dtype=torch.uint8, generator=g)
    codes = torch.arange(20).reshape(4, 5)
    batch = {"frames": frames.clone(), "move": torch.tensor([3, 5, 7, 9]), "codes": codes}
    swapped = swapped_code_rows(batch, 0, 2)
    assert torch.equal(swapped["codes"][:2], codes[[1, 0]])
    assert torch.equal(swapped["codes"][2:], codes[2:])
    assert torch.equal(swapped["frames"], frames) and swapped["move"].tolist() == [3, 5, 7, 9]
    assert torch.equal(batch["codes"], codes)  # the batch given is left as it was
    assert swapped_code_rows(batch, 0, 1) is batch  # one row has no other row's codes
    torch.manual_seed(0)
    idm = IDMModule(
        domain="go", input_size=32, hidden=32, still_fraction=0.25, swap_codes_fraction=0.5
    )
    loss = idm.training_step(batch, 0)
    changed = still_rows(swapped, 1, 81)  # the last row still, the first two swapped
    assert torch.equal(changed["codes"][:2], codes[[1, 0]]) and changed["move"][-1] == 81
    torch.testing.assert_close(loss, F.cross_entropy(idm._outputs(changed), changed["move"]))
    unswapped = still_rows(batch, 1, 81)  # what the loss would be had no codes been swapped
    assert not torch.allclose(loss, F.cross_entropy(idm._outputs(unswapped), unswapped["move"]))
    with pytest.raises(ValueError, match="swap_codes_fraction=1.5 must be in"):
        IDMModule(swap_codes_fraction=1.5, hidden=32)
    with pytest.raises(ValueError, match="for the Go IDM"):
        IDMModule(domain="robot", swap_codes_fraction=0.25, hidden=32)
    with pytest.raises(ValueError, match="exceed 1: they take separate rows"):
        IDMModule(still_fraction=0.5, swap_codes_fraction=0.75, hidden=32)


def test_init_ckpt_starts_the_fit_from_a_pre_training(tmp_path):
    """``init_ckpt`` loads a pre-training's weights when the fit sets up; a missing file says what
    to do, and a pre-training on another code table (another LDM's codes) is refused."""
    torch.manual_seed(0)
    pre = IDMModule(fsq_levels=[4, 4, 4, 4, 4, 4], hidden=32)
    path = tmp_path / "pre.ckpt"
    torch.save({"state_dict": pre.state_dict()}, path)
    torch.manual_seed(1)
    fine = IDMModule(fsq_levels=[4, 4, 4, 4, 4, 4], hidden=32, init_ckpt=path)
    first = next(k for k in pre.state_dict() if k.endswith("weight"))
    assert not torch.equal(fine.state_dict()[first], pre.state_dict()[first])
    fine.setup("fit")
    for name, value in pre.state_dict().items():
        assert torch.equal(fine.state_dict()[name], value), name
    with pytest.raises(FileNotFoundError, match="fit that IDM first"):
        IDMModule(hidden=32, init_ckpt=tmp_path / "nope.ckpt").setup("fit")
    other = IDMModule(fsq_levels=[4, 4, 4, 4, 4, 4], hidden=32, init_ckpt=path)
    other.code_table = other.code_table.flip(0)  # as if read from another LDM
    with pytest.raises(ValueError, match="another LDM"):
        other.setup("fit")


def test_reader_move_from_grids():
    before = np.zeros((9, 9), np.int8)
    before[4, 4] = 1
    after = before.copy()
    after[2, 3] = 2
    assert move_from_grids(before, after) == 2 * 9 + 3
    assert move_from_grids(before, before) == 81  # pass
    # a capture removes stones: only the added point counts
    cap = after.copy()
    cap[4, 4] = 0
    assert move_from_grids(before, cap) == 2 * 9 + 3
    two = after.copy()
    two[0, 0] = 1
    assert move_from_grids(before, two) == UNREADABLE


def test_labels_from_meta():
    assert move_label({"move": 17}) == 17
    assert move_label({"move": None}) == 81
    assert move_label({"move": [2, 3]}) == 21
    assert move_label({"move": "pass"}) == 81
    assert move_label({"moves": [["b", [0, 1]], ["w", None]]}) == 1
    assert move_label({"move": "A1"}) == 0
    with pytest.raises(KeyError, match="move"):
        move_label({"ply": 3})
    acts = action_label({"actions": [[0.1, 0, 0, 0, 0, 0, -1.0], [0] * 7]})
    assert acts.shape == (7,) and acts[6] == -1.0


def test_code_table_comes_from_the_ldm_checkpoint(tmp_path):
    import lightning as L

    from videoworld.idm.module import load_idm
    from videoworld.ldm.module import LDMModule

    ldm = LDMModule(H=2, image_size=32, levels=[8, 5, 5, 5])
    trainer = L.Trainer(logger=False, enable_checkpointing=False, accelerator="cpu")
    trainer.strategy.connect(ldm)
    trainer.save_checkpoint(tmp_path / "ldm.ckpt")
    idm = IDMModule(ldm_ckpt=tmp_path / "ldm.ckpt", fsq_levels=LEVELS, hidden=32)
    idm.setup("fit")
    assert idm.hparams.fsq_levels == [8, 5, 5, 5]  # the LDM's levels win over the config's
    ids = torch.randint(0, 1000, (3, 2))
    torch.testing.assert_close(idm.codes_of(ids), ldm.ids_to_codes(ids))
    # the IDM checkpoint carries the table: loading needs no LDM
    trainer.strategy.connect(idm)
    trainer.save_checkpoint(tmp_path / "idm.ckpt")
    (tmp_path / "ldm.ckpt").unlink()
    torch.testing.assert_close(load_idm(tmp_path / "idm.ckpt").codes_of(ids), idm.codes_of(ids))
