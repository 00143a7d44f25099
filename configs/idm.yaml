# IDM (supplement A), CPU default: predicted next frame (+ current frame) and H LDM codes -> Go move.
# Only stage that reads labels: a labelled subset of the train games (data.label_fraction /
# data.label_games), validation on the whole val split. Metrics: runs/go/idm/idm_metrics.json.
seed_everything: 0
trainer:
  accelerator: cpu
  precision: 32-true
  max_steps: 1000
  check_val_every_n_epoch: null
  val_check_interval: 250
  log_every_n_steps: 20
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
    # True next frames only, as the paper's IDM (session 24). The option, issue 7's fine-tuning:
    # ar_ckpt: "${oc.env:VW_RUNS,runs}/go/ar/checkpoints/best.ckpt" with tokenizer_ckpt:
    # "${oc.env:VW_RUNS,runs}/go/tokenizer/checkpoints/best.ckpt" (name it: an AR fitted before
    # session 24 keeps a relative path) puts the AR's generated frame and codes in
    # generated_fraction of each batch; generated_target `consistent` (session 23) keeps such a
    # row only where the AR's z^1 is the true clip's, `label` keeps every row (the IDM then
    # learns to guess moves from x_t: a policy from labels). On session 24's main-job chain,
    # offline eval, IDM seeds 0 / 1 (docs/BENCHMARKS.md, "Go main job", session 24):
    #   consistent:  VideoWorld legal 97.1 / 96.9%, Best-Action 11.1 / 11.4%
    #   true frames: VideoWorld legal 98.5 / 99.2%, Best-Action 11.4 / 11.2%
    # (video-only 6.7% with each: it passes on every position). With ar_ckpt set (a quoted path,
    # as above) `make` also waits for the AR; with null the two train side by side (session 25).
    ar_ckpt: null
    tokenizer_ckpt: null
    generated_fraction: 0.5
    generated_target: consistent
    # still_fraction (session 32): this share of each batch shows no change (x_{t+1} := x_t) and
    # is labelled a pass, the clip's codes kept, so that a generated frame without a new stone
    # reads as a pass whatever its codes name. Main job's AR, 721 test positions, 8 symmetries
    # (`benchmarks/go_choice.py offline --positions 721 --agents idm:0:8`): legal 98.3 -> 100%
    # at 0.25 and at 0.05, but first-proposal Best-Action 11.2 -> 9.0 / 9.2%, Action-Value 16.9
    # -> 12.5% and passes 46.5 -> 73%: where the AR draws no stone its codes still name the
    # right move often enough to count. Since session 39 Best-Action scores the chosen move (a
    # proposed pass is resampled). With session 40's 2500-step ARs, the eval stage offline
    # (`videoworld test --config configs/eval.yaml --data.init_args.arena_games 0`, 721
    # positions): VideoWorld legal 96.1 -> 98.2% at 0.05 (97.9% at 0.25), Best-Action 10.0 ->
    # 9.8%, Action-Value 19.0 -> 19.1%, passes 28.8 -> 43.4%; video-only Best-Action 22.2 ->
    # 22.6%. So 0.05 since session 40.
    still_fraction: 0.05
    # swap_codes_fraction (session 40): this share of each batch gets another clip's codes, the
    # frame's move kept as the label, aimed at the illegal first proposals on an occupied point
    # where the frame shows a legal stone (18 of the 31 in session 40's `make all`). IDMs fitted
    # alone, 2 threads, scored on that run's ARs (`go_choice offline --positions 721 --agents
    # idm:0:8`): 0.25 gave legal 95.7% (95.3% at 0), Best-Action 10.0% (10.1%), 20 such
    # proposals (21). So it is off.
    swap_codes_fraction: 0.0
    fsq_levels: [4, 4, 4, 4, 4, 4]  # fallback only: the LDM checkpoint's levels win
    board_size: 9
    stack_current: true      # x_t stacked before x_{t+1}: 6 input channels
    coord_channels: false    # CoordConv maps (not in the paper; no gain measured at 200 steps)
    input_size: 64           # frames resized for the CPU (a 9x9 board needs ~7 px per point)
    width: 512
    hidden: 512
    lr: 1.0e-3               # the paper: 1e-4 for 1M steps; the CPU budget is ~1k steps
    weight_decay: 0.01
data:
  class_path: videoworld.idm.data.IDMData
  init_args:
    data_dir: "${oc.env:VW_DATA,data}/go"
    domain: go
    batch_size: 32
    num_workers: 0
    shuffle_buffer: 1000
    label_fraction: 0.2      # share of train games with labels ("few labels")
    label_games: null
    seed: 0
