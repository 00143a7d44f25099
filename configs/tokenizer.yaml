# Tokenizer (paper Sec. 3.1), CPU default for `make all`: 64 px Go boards -> 8x8 tokens of 240 ids.
# (measurements behind the choice of grid and levels: see the end of this file)
seed_everything: 0
trainer:
  accelerator: cpu
  devices: 1
  precision: bf16-mixed
  max_steps: 1000
  val_check_interval: 500
  check_val_every_n_epoch: null
  # the fit's validations read 20 batches (640 frames). Session 26's main job validated on all
  # 2036 val frames: 99 s at step 500 (one thread, from the gap in its TensorBoard events), and
  # again at the end. `make tokenizer` then validates best.ckpt on the whole val split
  # (tokenizer_quality.json).
  limit_val_batches: 20
  num_sanity_val_steps: 0
  log_every_n_steps: 20
  gradient_clip_val: 1.0
  enable_progress_bar: false
  logger:
    class_path: lightning.pytorch.loggers.TensorBoardLogger
    init_args: {save_dir: "${oc.env:VW_RUNS,runs}/go", name: tokenizer, version: ""}
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args:
        dirpath: "${oc.env:VW_RUNS,runs}/go/tokenizer/checkpoints"
        filename: best
        monitor: val/loss
        save_last: true
        enable_version_counter: false
    - class_path: videoworld.data.export.MirrorShardWriter
      init_args: {output: tokens, source: frames, recipe: tokenizer export}
model:
  class_path: videoworld.tokenizer.module.TokenizerModule
  init_args:
    image_size: 64
    grid: 8
    levels: [8, 6, 5]
    channels: 32
    channel_mult: [1, 2, 2]
    num_res_blocks: 1
    norm_groups: 8
    recon_loss: l1
    adv_weight: 0.0
    lr: 0.002
    weight_decay: 0.0
    betas: [0.9, 0.99]
    warmup_steps: 100
    min_lr_ratio: 0.05
    image_every_n_steps: 250
    num_images: 8
    board_reader: "videoworld.go.render:read_board"
data:
  class_path: videoworld.tokenizer.data.TokenizerData
  init_args:
    data_dir: "${oc.env:VW_DATA,data}/go"
    batch_size: 16
    frames_per_clip: 2
    go_symmetry: true
    num_workers: 0
    shuffle_buffer: 1000

# -- why 8x8 tokens of FSQ [8,6,5] (240 ids) -------------------------------------------------------
# Measured on 2 shared cores, 1 torch thread, bf16-mixed, batch 16 clips x 2 frames, L1 loss.
# "val" = the val split the run was fit with; "test" = the 50 test games (1442 frames, unseen).
# Go bar: boards >= 99.5%, intersections >= 99.95%; usage >= 50% of ids.
#  grid  levels (ids)        net (channel_mult)  steps  data       boards  inters.  PSNR  usage
#  4x4   [8,5,5,5] (1000)    32 x [1,2,2,4]      1000   89 games   5.4%    91.5%    20.6  17.5% (val)
#  8x8   [8,5,5,5] (1000)    32 x [1,2,2]         500   89 games   100%    100%     29.2  16.6% (val, 74 frames)
#                                                                  99.58%  99.995%  28.4  55.7% (test)
#  8x8   [8,6,5]   (240)     32 x [1,2,2]         800   89 games   100%    100%     32.2  58.8% (val, 74 frames)
#                                                                  99.86%  99.998%  31.6  99.6% (test)
#  8x8   [8,6,5]   (240)     32 x [1,2,2]        1000   328 games  100%    100%     33.4  97.1% (val, 638 frames)
#        (this config, `make tokenizer`)                           100%    100%     34.2  97.5% (test)
# 4x4 (the paper's 16 tokens) learns far too slowly for a CPU budget (5% of boards after 1000
# steps); 8x8 passes by step 500. With 1000 ids the usage bar fails on small val splits (Go boards
# have few distinct 8x8-pixel patches); 240 ids reconstruct better and are all used, and they keep
# the AR stage's vocabulary small. 64 tokens per frame: the AR sequence is 64+H+64 (+ specials).
# Time of `make tokenizer` on the 328-game set (5524 train clips), 2 cores shared with other jobs
# (load ~8), OMP_NUM_THREADS=1: fit 1000 steps 9.4 min wall, validate 40 s, export of
# train/val/test 77 s; the whole make including rendering the frames: 705 s wall, 343 s user CPU.
