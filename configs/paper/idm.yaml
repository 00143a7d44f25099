# IDM paper tier (supplement A): AdamW lr 1e-4, 1M steps, full-resolution frames, GPU DDP.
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
    init_args: {save_dir: "${oc.env:VW_RUNS,runs}/go", name: idm, version: ""}
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args:
        dirpath: "${oc.env:VW_RUNS,runs}/go/idm/checkpoints"
        filename: best
        monitor: val/loss
        save_last: true
        enable_version_counter: false
model:
  class_path: videoworld.idm.module.IDMModule
  init_args:
    domain: go
    ldm_ckpt: "${oc.env:VW_RUNS,runs}/go/ldm/checkpoints/best.ckpt"
    fsq_levels: [8, 8, 8, 5, 5, 5]
    board_size: 9
    stack_current: true
    coord_channels: false
    input_size: null         # the frames as rendered (256 px in the release)
    width: 512
    hidden: 512
    lr: 1.0e-4
    weight_decay: 0.01
data:
  class_path: videoworld.idm.data.IDMData
  init_args:
    data_dir: "${oc.env:VW_DATA,data}/go"
    domain: go
    batch_size: 64
    num_workers: 8
    shuffle_buffer: 5000
    label_fraction: 0.01
    label_games: null
    seed: 0
