# LDM (supplement Alg. 1), robot CPU default: 64 px static-camera clips of 1+H = 10 frames (H = 9,
# the release's CALVIN config), patch-8 embedding, 64 channels, FSQ [4,4,4,4,4,4] (4096 codes: the
# robot AR configs' code_vocab). The same deviations from Alg. 1 and Table A.1 as configs/ldm.yaml
# (found on Go; their reasons are general: docs/ARCHITECTURE.md "LDM stage").
seed_everything: 0
trainer:
  accelerator: cpu
  devices: 1
  precision: 32-true
  max_steps: 1000
  val_check_interval: 250
  check_val_every_n_epoch: null
  limit_val_batches: 32
  num_sanity_val_steps: 0
  log_every_n_steps: 20
  gradient_clip_val: 1.0
  enable_progress_bar: false
  logger:
    class_path: lightning.pytorch.loggers.TensorBoardLogger
    init_args: {save_dir: "${oc.env:VW_RUNS,runs}/robot", name: ldm, version: ""}
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args:
        dirpath: "${oc.env:VW_RUNS,runs}/robot/ldm/checkpoints"
        filename: best
        monitor: val/loss
        save_last: true
        enable_version_counter: false
    - class_path: videoworld.data.export.MirrorShardWriter
      init_args: {output: codes, source: frames, recipe: ldm export}
model:
  class_path: videoworld.ldm.module.LDMModule
  init_args:
    H: 9
    image_size: 64
    patch: 8
    channels: [64]
    levels: [4, 4, 4, 4, 4, 4]
    kt: 3
    res_blocks: 1
    mid_dilations: []
    heads: 4
    decoder_pe: true
    temporal_cumsum: true
    change_values: true
    code_batchnorm: true
    change_reference: previous
    change_only: true
    value_pe: true
    first_frame_skip: true
    code_map: true
    fsq_batchnorm: true
    l1_weight: 0.0
    lr: 3.0e-3
    weight_decay: 0.01
    betas: [0.9, 0.99]
    warmup_steps: 100
    min_lr_ratio: 0.05
    board_reader: null
    evidence_points: 2000
    image_clips: 4
data:
  class_path: videoworld.ldm.data.LDMData
  init_args:
    data_dir: "${oc.env:VW_DATA,data}/robot"
    batch_size: 16
    num_workers: 0
    shuffle_buffer: 2000
