# Tokenizer (paper Sec. 3.1), robot CPU default: 64 px static-camera frames -> 8x8 tokens of 1000 ids.
# (measurements behind the choice: see the end of this file)
seed_everything: 0
trainer:
  accelerator: cpu
  devices: 1
  precision: bf16-mixed
  max_steps: 2500
  val_check_interval: 500
  check_val_every_n_epoch: null
  # the fit's validations read 20 batches (640 frames). Session 27's main job validated on all
  # 4354 val frames: 178-186 s each at steps 500-2000 (from the gaps in its TensorBoard events),
  # and a fifth at the end, about half of its 29.4-min fit; val/loss fell at every one. `make
  # tokenizer` then validates best.ckpt on the whole val split (tokenizer_quality.json).
  limit_val_batches: 20
  num_sanity_val_steps: 0
  log_every_n_steps: 20
  gradient_clip_val: 1.0
  enable_progress_bar: false
  logger:
    class_path: lightning.pytorch.loggers.TensorBoardLogger
    init_args: {save_dir: "${oc.env:VW_RUNS,runs}/robot", name: tokenizer, version: ""}
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args:
        dirpath: "${oc.env:VW_RUNS,runs}/robot/tokenizer/checkpoints"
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
    levels: [8, 5, 5, 5]
    channels: 32
    channel_mult: [1, 2, 2]
    num_res_blocks: 1
    norm_groups: 8
    recon_loss: l1
    # session 11: with the plain mean L1 the decoder paints the blocks over with the table (each
    # covers ~0.4% of a frame; benchmarks/robot_probe.py). hard_weight 1.0 (+ the mean L1 of each
    # frame's worst 2% of pixels) draws them again (val PSNR 29.38 dB), but the oracle did worse
    # on its ids: 37 of 144 rollouts against 57 of 144 (docs/BENCHMARKS.md, robot, session 11).
    # So it stays off.
    hard_weight: 0.0
    hard_fraction: 0.02
    adv_weight: 0.0
    lr: 0.002
    weight_decay: 0.0
    betas: [0.9, 0.99]
    warmup_steps: 100
    min_lr_ratio: 0.05
    image_every_n_steps: 250
    num_images: 8
    board_reader: null
data:
  class_path: videoworld.tokenizer.data.TokenizerData
  init_args:
    data_dir: "${oc.env:VW_DATA,data}/robot"
    batch_size: 16
    # the export's clips per batch: each distinct frame of a batch is encoded once, and 128
    # consecutive 10-frame clips share most frames (session 16, 2 threads, a one-off profile of
    # the predict loop: 3.85 against 5.12 ms per clip at 16; session 16's main job exported the
    # 53,517 train clips in 3.2 min, session 15's at 16 in 5.2 on a slower machine)
    predict_batch_size: 128
    frames_per_clip: 2
    go_symmetry: false
    num_workers: 0
    shuffle_buffer: 1000

# -- why 8x8 tokens of FSQ [8,5,5,5] (1000 ids), 2500 steps -----------------------------------------
# Robot bar: PSNR >= 28 dB on the val split; usage >= 50% of ids. Measured 2026-12-14 with
# `make tokenizer DOMAIN=robot` (OMP_NUM_THREADS=1, 2 cores shared with an LDM run), data from
# `make data DOMAIN=robot` (288 train / 48 val expert episodes, 64 px; val: 4354 frames), L1 loss:
#  grid  levels (ids)      net (channel_mult)  steps  val PSNR           SSIM   usage
#  8x8   [8,5,5,5] (1000)  32 x [1,2,2]         1000  27.06 dB (fails)   0.914  95.4%
#  8x8   [8,5,5,5] (1000)  32 x [1,2,2]         2500  28.63 dB (passes)  0.939  98.8%  <- this
#        (val PSNR during that run: 25.68 at step 500, 27.53 at 1000, 28.51 at 2000)
# The first draft's 4x4 grid (the paper's 16 tokens) is what the Go measurements rule out on a CPU
# budget (configs/tokenizer.yaml). The 2500-step fit took ~27 min wall on the shared cores.
# Session 6, 1152 train episodes (the recipe's new default), `make all DOMAIN=robot` alone on 2
# threads: fit 15.6 min, val PSNR 28.73 dB, SSIM 0.940, usage 95.9% (passes).
