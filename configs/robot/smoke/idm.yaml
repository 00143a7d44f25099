# Robot IDM, smoke tier: configs/robot/idm.yaml shrunk (tests: 32 px, H = 2); one labelled episode, no
# shuffling, so every epoch is the same batches.
seed_everything: 0
trainer:
  accelerator: cpu
  precision: 32-true
  max_steps: 30
  check_val_every_n_epoch: null
  val_check_interval: 30
  limit_val_batches: 2
  num_sanity_val_steps: 0
  log_every_n_steps: 5
  enable_progress_bar: false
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
    ar_ckpt: "${oc.env:VW_RUNS,runs}/robot/ar/checkpoints/best.ckpt"  # its generated inputs
    generated_fraction: 0.5
    tokenizer_ckpt: "${oc.env:VW_RUNS,runs}/robot/tokenizer/checkpoints/best.ckpt"  # draws its next frames
    fsq_levels: [8, 5, 5, 5]  # fallback only: the LDM checkpoint's levels win
    stack_current: true
    coord_channels: false
    proprio: true            # as the default: the closed loop feeds the robot state
    input_size: 32
    width: 512
    hidden: 64
    lr: 1.0e-3
    weight_decay: 0.01
    # chunk: as the default, bounded by the smoke clips' H = 2
    chunk: 2
    ensemble_decay: 0.01
data:
  class_path: videoworld.idm.data.IDMData
  init_args:
    data_dir: "${oc.env:VW_DATA,data}/robot"
    domain: robot
    batch_size: 4
    num_workers: 0
    shuffle_buffer: 0
    label_fraction: 1.0
    label_games: 1
    seed: 0
    chunk: 2  # = model.init_args.chunk
