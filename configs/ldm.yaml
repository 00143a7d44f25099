# LDM (supplement Alg. 1), CPU default for `make all` (DOMAIN=go): 64 px clips of 1+H = 6 frames,
# patch-8 embedding to an 8x8 grid, 64 channels (the code width C), FSQ levels [4,4,4,4,4,4] (4096
# codes: the AR config's code_vocab) with fsq_batchnorm. Deviations from Table A.1 for a short CPU
# run: lr 3e-3, betas (0.9, 0.99), batch 16, 100 warm-up steps (the paper: 5.4e-5, (0.5, 0.9), 3e4
# warm-up, 1e5 steps); fp32.
# Deviations from Alg. 1 (all causal; docs/ARCHITECTURE.md "LDM"), found by ablation on 6,000 train
# / 400 val clips, 1 thread, future-frame MSE / copy-frame-0 MSE ("ratio") and next-board read at
# step 250 / 1000 (`benchmarks/ldm_ablation.py --overrides ...` reruns each row):
#   the config of session 1 (broadcast codes, mid residual blocks, no skip)   1.86 / 1.13, 5%
#   + first_frame_skip + zero-initialised last layer                          1.03, 5%
#   + value_pe, change_reference previous, decoder PE x codes                 1.02, 5%
#   decoder fed the pixel-read move instead of z (`--oracle-codes --steps 300 --train-clips 2000`,
#   training-batch ratio): this decoder 0.62 after 300 steps; broadcast codes with the mid
#   residual blocks (`--overrides '{"code_map": false, "mid_dilations": [1, 2]}'`) 0.62 too, so
#   both can draw a move they are told; the gain of the next row shows with learned codes only
#   + code_map, mid_dilations [] (this decoder), continuous z (no FSQ)       0.68, next-board 66%
#   the same with FSQ [8,5,5,5] + per-step BatchNorm                         0.97 / 0.90, 5%
#   + change_only (frame 0 is a "no change" sink: z carries no board)        0.94 / 0.83, 19%  <- session 2
#   LayerNorm + gain instead of BatchNorm: 1 code per step; FSQ [4,4,4,4,4]: 0.96 at 750, 5%
# The FSQ bottleneck is what slows learning (66% without it, 19% with it at the same step).
# Each row is one seed. `benchmarks/ldm_ablation.py` (same seed) reproduces the marked row
# exactly on the 1000-game data: 0.94 / 0.83, 19.2% at 1000. Scaling z before FSQ by 0.5 or 3
# (BatchNorm weight) made it worse (0.96-0.97 at 1000, 4.5%).
# The paper's FSQ levels [8,8,8,5,5,5] (6 dims, 64,000 codes) learn faster:
# `--overrides '{"levels": [8, 8, 8, 5, 5, 5]}'` gives 0.936 / 14.2% at 250, 0.835 / 22.8% at
# 500 and 0.730 / 43.5% at 1000. Other 6-dim levels at 1000 steps: [3,3,3,3,3,3] (729 codes)
# 0.763 / 31.5%, [4,4,4,4,4,4] (4096) 0.815 / 23.2%.
# Session 3 (same harness, one seed, 1000 steps unless said; "not kept" = the switch was removed):
#   --no-fsq (continuous 64-wide z)                               0.597 / 81.5% at 250, 91% at 500
#   --no-round (FSQ's 4-dim projection + tanh, no rounding)       0.945 / 4.5% at 500
#     so the narrow projection, not the rounding, is what slows learning
#   an MLP (2 x 256) on each code before code_map (not kept)      0.965 / 4.5%
#   FSQ noise dropout 0.5 (library option, not kept)              0.907 / 12% at 750
#   10 binary dims [2]*10 / [3]*7, symmetric bins (not kept)      0.827 / 27.8%, 0.798 / 32.8% at 750
#   fsq_batchnorm (BatchNorm between FSQ's project_in and bound):
#     [8,5,5,5] 0.797 / 28.5%; [8,8,8,5,5,5] 0.684 / 53.0%; [3]*6 0.763 / 29.0%;
#     [4]*6 0.678 / 52.5%                                                      <- this config
#   [4]*6 + fsq_batchnorm with --steps 3000: 0.667 / 57.8% at 1000, 0.627 / 65.5% at 1500,
#     0.595 / 67.2% at 2000, 0.568 / 69.0% at 3000 (distinct codes per step 89-106 of 400 clips)
#   + query h sees frames 0 and h only (not kept)                 0.681 / 50.5%
#   + a learned vector per code id added to the decoder input     0.703 / 46.5% at 750 (not kept)
#   kt 1 (per-frame encoder)                                      1.26 at 500: worse than copying
# [4]*6 keeps the AR's code range at 4096 ids (the paper's levels would need 64,000); with
# fsq_batchnorm the paper's levels are no better at 1000 steps (53.0% against 52.5%).
# This config in `make all` (3000 steps, 512 val clips, 2026-12-14, session 3): mse_ratio 0.544
# (per step h 0.34-0.62), next board read right 71.5% (bar: 95%, NOT met; session 2's [8,5,5,5]
# config: 0.784, 31.3%), distinct codes per step 93-102 (perplexity 61-79). The misses
# (`benchmarks/ldm_ablation.py --ckpt runs/go/ldm/checkpoints/best.ckpt --val-clips 512`): 4.3% of
# the clips capture stones and the captures are never drawn; 132 of 489 new stones (27%) are drawn
# too faintly to read (all read as empty, none at a wrong point).
# Session 7: code_table (a learned [C, 8, 8] map per code id added to code_map's output; its own
# lr, x code_table_lr_scale; see videoworld/ldm/model.py). The faint stones are the linear
# code_map's: it can only draw combinations of 6 maps. Same harness, one seed each, next board
# at 1000 steps: without it 52.5%; with it, table lr x1 56.8%, x10 69.5%, x20 58.8%, x50 43.5%;
# a 64-wide vector per id before code_map instead of a map (x10) 31% at 500 (x10 map: 51%).
# x10 with --steps 3000: 72.5% at 1000, 77.5% at 1500, 81.0% at 2000, 84.0% at 3000 (without:
# 57.8 / 65.5 / 67.2 / 69.0). In `make all` (session 7, fresh clone, 512 val clips): mse_ratio
# 0.419, next board 83.0% (bar 95%, NOT met; session 3: 0.544, 71.5%), distinct codes per step
# 100-168. Captures (4.75% of clips) are still never drawn.
# fused_adamw: the table's 16.7M weights cost 421 ms per AdamW step unfused, 28 ms fused (1 thread,
# shared cores: `python -m benchmarks.ldm_step`).
# Session 8: change_weight (MSE weighted by 1 + w * |x_t - x_0|, pixels only; session 4 found it
# hurt frame 1 without the table). With the table, same harness, `--change-weight w --misses`,
# 1000 steps, 400 val clips; next board / ratio / frames 2-5 read right / faint new black stones:
#   w 0 (x10 table, above)   69.5% / -     / -                     / -
#   w 1                      72.0% / 0.544 / 30.5 / 25.0 / 14.5 / 13.5% / 82 of 382
#   w 3                      79.2% / 0.644 / 45.8 / 39.2 / 29.5 / 25.8% / 38 of 382  <- this config
#   w 6                      77.2% / 0.792 / 48.5 / 38.8 / 30.8 / 26.8% / 19 of 382
# Larger w draws the changes more boldly (White's replies too) but redraws the static board less
# well (the ratio rises), which costs whole-board reads. Captures are still not drawn.
# Session 9: mid_dilations [1] (one causal residual block, kt 3, at the latent grid before the last
# layer: frame t's change now sees the decoder inputs of times t-2..t too, for frame 1 the first
# frame's features, so the decoder draws a stone on the board it can see). Same harness, cw 3, `--overrides '{"mid_dilations": [1]}'
# --misses`; next board / ratio / faint new black stones at frame 1:
#   mid []   (session 8)  1000 steps  79.2% / 0.644 / 38 of 382
#   mid [1]               1000 steps  94.0% / 0.348 / 1 of 382    <- this config
#   mid [1, 1]            1000 steps  93.3% / 0.354 / 2 of 382
#   mid [1], cw 6         1000 steps  89.3% / 0.521 / 0 of 382 (3 of 24 captured stones removed)
#   mid [1], --steps 3000: 89.8 / 92.8 / 95.2 / 94.5 / 94.8% at 1000 / 1500 / 2000 / 2500 / 3000,
#     ratio 0.159; at 3000 the only misses left are 2 faint stones and the 19 capture clips
#     (4.75%; none of their 24 captured stones removed). 25% more time per step (426 s per 1000).
seed_everything: 0
trainer:
  accelerator: cpu
  devices: 1
  # bf16-mixed (session 22): FSQ stays fp32 (LatentDynamicsModel.quantize). The same 3000 steps on
  # session 21's frames, 1 thread: val mse_ratio 0.125 (fp32: 0.129), next board 95.1% (95.1%),
  # 0.25-0.32 s a step against 0.40-0.48 (docs/BENCHMARKS.md, "Go main job", session 22)
  precision: bf16-mixed
  max_steps: 3000
  val_check_interval: 1000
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
    levels: [4, 4, 4, 4, 4, 4]
    kt: 3
    res_blocks: 1
    mid_dilations: [1]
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
    code_table: true
    code_table_lr_scale: 10.0
    fused_adamw: true
    l1_weight: 0.0
    change_weight: 3.0
    lr: 3.0e-3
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
