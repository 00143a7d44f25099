# IDM, robot paper tier (supplement A): the predicted 256 px frame (+ the current one) and the 9
# codes -> the 7-D action, AdamW lr 1e-4 for 1M steps, on a labelled subset of the train episodes
# (the CPU default's 20%). As configs/robot/idm.yaml it also reads the robot state at x_t
# (proprio; not in the paper's IDM: VideoWorld 26.4% against 2.8% pixels only at the CPU default,
# docs/BENCHMARKS.md). 8 GPUs, DDP, bf16-mixed. Not run in this repository.
seed_everything: 0
trainer:
  accelerator: gpu
  devices: 8
  strategy: ddp
  precision: bf16-mixed
  max_steps: 1000000
  check_val_every_n_epoch: null
  val_check_interval: 10000
  log_every_n_steps: 100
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
    ar_ckpt: null
    fsq_levels: [8, 8, 8, 5, 5, 5]  # fallback only: the LDM checkpoint's levels win
    gripper_loss: bce
    stack_current: true
    coord_channels: false
    proprio: true
    input_size: null         # the frames as rendered (256 px)
    width: 512
    hidden: 512
    lr: 1.0e-4
    weight_decay: 0.01
    # chunk: the next 8 actions (the CPU default's; not in the paper, see configs/robot/idm.yaml)
    chunk: 8
    ensemble_decay: 0.01
data:
  class_path: videoworld.idm.data.IDMData
  init_args:
    data_dir: "${oc.env:VW_DATA,data}/robot"
    domain: robot
    batch_size: 64
    num_workers: 8
    shuffle_buffer: 5000
    label_fraction: 0.2
    label_games: null
    seed: 0
    chunk: 8  # = model.init_args.chunk
