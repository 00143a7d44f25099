# LDM (supplement Alg. 1), CPU default for `make all` (DOMAIN=go): 64 px clips of 1+H = 6 frames,
# patch-8 embedding to an 8x8 grid, 64 channels (the code width C), FSQ levels [8,5,5,5] (1000 codes: the AR
# config's code_vocab). Deviations from Table A.1 for a ~10-minute CPU run: lr 5e-3, betas
# (0.9, 0.99), batch 16, 100 warm-up steps (the paper: 5.4e-5, (0.5, 0.9), 3e4 warm-up, 1e5
# steps); fp32 (bf16 autocast is not faster for these 3D convolutions on CPU).
# Code collapse fix (not in Alg. 1, both causal): code_batchnorm (BatchNorm of z before FSQ,
# statistics per step h) and change_values (query values/keys of frames 1..h carry their feature
# difference to frame 0). Measured on the ~1,800 shipped train clips, 89 val clips, 2 loaded cores:
# without code_batchnorm every step used 1 code up to step 1000 (also with a LayerNorm + learnable
# gain 3 before FSQ, and lr 2e-3 / 5e-3 / 8e-3): mse_ratio 1.16 vs copying frame 0, next-board 5.6%;
# with it: step 250 18/9/10/15/9 distinct codes per step h, step 1000 60/50/50/61/59, but the
# decoder does not use them yet: mse_ratio 1.13, next-board 5.6% (= pass clips): NOT at the bar.
# ~0.3 CPU-s per training step (model alone), ~0.5 CPU-s per step in `videoworld fit` incl. data.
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
    init_args: {save_dir: "${oc.env:VW_RUNS,runs}/go", name: ldm, version: ""}
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args:
        dirpath: "${oc.env:VW_RUNS,runs}/go/ldm/checkpoints"
        filename: best
        monitor: val/loss
        save_last: true
        enable_version_counter: false
    - class_path: videoworld.data.export.MirrorShardWriter
      init_args: {output: codes, source: frames, recipe: ldm export}
model:
  class_path: videoworld.ldm.module.LDMModule
  init_args:
    H: 5
    image_size: 64
    patch: 8
    channels: [64]
    levels: [8, 5, 5, 5]
    kt: 3
    res_blocks: 1
    mid_dilations: [1, 2]
    heads: 4
    decoder_pe: true
    temporal_cumsum: true
    change_values: true
    code_batchnorm: true
    l1_weight: 0.0
    lr: 5.0e-3
    weight_decay: 0.01
    betas: [0.9, 0.99]
    warmup_steps: 100
    min_lr_ratio: 0.05
    board_reader: videoworld.go.render:read_board
    evidence_points: 2000
    image_clips: 4
data:
  class_path: videoworld.ldm.data.LDMData
  init_args:
    data_dir: "${oc.env:VW_DATA,data}/go"
    batch_size: 16
    num_workers: 0
    shuffle_buffer: 2000
