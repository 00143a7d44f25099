# IDM (supplement A), CPU default: predicted next frame (+ current frame) and H LDM codes -> robot action (7-D).
# Only stage that reads labels: a labelled subset of the train episodes (data.label_fraction /
# data.label_games), validation on the whole val split. Metrics: runs/robot/idm/idm_metrics.json.
seed_everything: 0
trainer:
  accelerator: cpu
  precision: 32-true
  max_steps: 1000
  check_val_every_n_epoch: null
  val_check_interval: 250
  log_every_n_steps: 20
  logger:
    class_path: lightning.pytorch.loggers.TensorBoardLogger
    init_args: {save_dir: "${oc.env:VW_RUNS,runs}/robot", name: idm, version: ""}
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args:
        dirpath: "${oc.env:VW_RUNS,runs}/robot/idm/checkpoints"
        filename: best
        monitor: val/loss
        save_last: true
        enable_version_counter: false
model:
  class_path: videoworld.idm.module.IDMModule
  init_args:
    domain: robot
    ldm_ckpt: "${oc.env:VW_RUNS,runs}/robot/ldm/checkpoints/best.ckpt"
    # ar_ckpt (session 15, off): half of each batch from the robot AR's generated frame and codes
    # (set tokenizer_ckpt too); VideoWorld 5.6 / 12.5% on two IDM seeds against 2.8 / 8.3%
    # without, within noise, for a slower fit (about 20 min on one shared thread; not timed
    # alone at 2 threads) (docs/BENCHMARKS.md)
    ar_ckpt: null
    fsq_levels: [4, 4, 4, 4, 4, 4]  # fallback only: the LDM checkpoint's levels win
    gripper_loss: bce        # gripper as open/close classification; mse = the paper's all-MSE
    stack_current: true      # x_t stacked before x_{t+1}: 6 input channels
    coord_channels: false    # CoordConv maps (not in the paper; no gain measured at 200 steps)
    proprio: true            # + the robot state at x_t (CALVIN robot_obs; not in the paper's IDM):
                             # VideoWorld 26.4% against 2.8% pixels only (session 8, docs/BENCHMARKS.md)
    input_size: 64           # static camera frames (64 px on the CPU default)
    width: 512
    hidden: 512
    lr: 1.0e-3               # the paper: 1e-4 for 1M steps; the CPU budget is ~1k steps
    weight_decay: 0.01
    # chunk: the clip's next 8 actions, executed as the oracle's temporal ensemble (not in the
    # paper). On session 34's chain VideoWorld rose from 5.6% to 16.7% and video-only fell from
    # 6.9% to 1.4% (docs/BENCHMARKS.md, "Robot main job", session 35). data.init_args.chunk
    # must match it
    chunk: 8
    ensemble_decay: 0.01
data:
  class_path: videoworld.idm.data.IDMData
  init_args:
    data_dir: "${oc.env:VW_DATA,data}/robot"
    domain: robot
    batch_size: 32
    num_workers: 0
    shuffle_buffer: 1000
    label_fraction: 0.2      # share of train episodes with labels ("few labels")
    label_games: null
    seed: 0
    chunk: 8  # = model.init_args.chunk
