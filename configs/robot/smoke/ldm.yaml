# Robot LDM, smoke tier: configs/robot/ldm.yaml shrunk to seconds (tests: robot_demos.py --image-size 32 --H 2).
seed_everything: 0
trainer:
  accelerator: cpu
  devices: 1
  precision: 32-true
  max_steps: 20
  val_check_interval: 20
  check_val_every_n_epoch: null
  limit_val_batches: 2
  num_sanity_val_steps: 0
  log_every_n_steps: 5
  enable_progress_bar: false
  enable_model_summary: false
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
    H: 2
    image_size: 32
    patch: 4
    channels: [16]
    levels: [8, 5, 5, 5]
    kt: 3
    res_blocks: 1
    mid_dilations: [1, 2]
    heads: 2
    decoder_pe: true
    temporal_cumsum: true
    lr: 3.0e-3
    warmup_steps: 5
    board_reader: null
    evidence_points: 64
    image_clips: 2
data:
  class_path: videoworld.ldm.data.LDMData
  init_args:
    data_dir: "${oc.env:VW_DATA,data}/robot"
    batch_size: 4
    num_workers: 0
    shuffle_buffer: 8
