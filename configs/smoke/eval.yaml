# Go evaluation, smoke tier: the CPU default shrunk (a few positions, two short games).
seed_everything: 0
trainer:
  accelerator: cpu
  devices: 1
  precision: 32-true
  logger:
    class_path: lightning.pytorch.loggers.TensorBoardLogger
    init_args: {save_dir: "${oc.env:VW_RUNS,runs}/go", name: eval, version: ""}
  enable_checkpointing: false
  enable_model_summary: false
  enable_progress_bar: false
model:
  class_path: videoworld.evaluate.go_module.GoEvalModule
  init_args:
    ar_ckpt: "${oc.env:VW_RUNS,runs}/go/ar/checkpoints/best.ckpt"
    # both ARs' tokenizer, named here: an AR keeps the path it had at fit time, often relative
    tokenizer_ckpt: "${oc.env:VW_RUNS,runs}/go/tokenizer/checkpoints/best.ckpt"
    video_only_ckpt: "${oc.env:VW_RUNS,runs}/go/ar_video_only/checkpoints/best.ckpt"
    idm_ckpt: "${oc.env:VW_RUNS,runs}/go/idm/checkpoints/best.ckpt"
    ldm_ckpt: "${oc.env:VW_RUNS,runs}/go/ldm/checkpoints/best.ckpt"
    mover: idm
    max_retries: 2
    branch: 2             # as the default's 8: pooled over the top move codes
    opponents: [gnugo-l1]
    ladder: []
    arena_workers: 1
    max_moves: 40
    referee: false
    report: "${oc.env:VW_RUNS,runs}/go/report.md"
    strip_size: 2
data:
  class_path: videoworld.evaluate.go_data.GoEvalData
  init_args:
    data_dir: "${oc.env:VW_DATA,data}/go"
    batch_size: 4
    max_positions: 8
    arena_games: 2
    games_per_batch: 2
