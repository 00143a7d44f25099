# IDM smoke tier (tests, `make all TIER=smoke`): the CPU default shrunk to seconds. One labelled
# game and no shuffling: every epoch is the same batch, so the run overfits it.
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
    ar_ckpt: "${oc.env:VW_RUNS,runs}/go/ar/checkpoints/best.ckpt"  # its generated inputs (issue 7)
    # the AR's tokenizer, named here: an AR fitted before session 24 keeps a relative path
    tokenizer_ckpt: "${oc.env:VW_RUNS,runs}/go/tokenizer/checkpoints/best.ckpt"
    generated_fraction: 0.5  # share of each training batch with the AR's next frame and codes
    generated_target: consistent  # generated rows whose z^1 is the true clip's (as default)
    fsq_levels: [8, 5, 5, 5]  # fallback only: the LDM checkpoint's levels win
    board_size: 9
    stack_current: true
    coord_channels: false
    input_size: 32
    width: 512
    hidden: 64
    lr: 1.0e-3
    weight_decay: 0.01
data:
  class_path: videoworld.idm.data.IDMData
  init_args:
    data_dir: "${oc.env:VW_DATA,data}/go"
    domain: go
    batch_size: 4
    num_workers: 0
    shuffle_buffer: 0
    label_fraction: 1.0
    label_games: 1
    seed: 0
