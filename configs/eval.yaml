# Go evaluation stage, CPU default (paper Sec. 5.1, Table 1): offline metrics on the test split
# against GNU Go level 10's stored labels, and an arena against random / GNU Go levels 1, 5, 10.
# `make eval` / `videoworld test --config configs/eval.yaml` / `videoworld eval go`.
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
model:
  class_path: videoworld.evaluate.go_module.GoEvalModule
  init_args:
    ar_ckpt: "${oc.env:VW_RUNS,runs}/go/ar/checkpoints/best.ckpt"
    video_only_ckpt: "${oc.env:VW_RUNS,runs}/go/ar_video_only/checkpoints/best.ckpt"
    idm_ckpt: "${oc.env:VW_RUNS,runs}/go/idm/checkpoints/best.ckpt"
    ldm_ckpt: "${oc.env:VW_RUNS,runs}/go/ldm/checkpoints/best.ckpt"
    mover: idm
    max_retries: 8
    resample_pass: true   # a proposed pass is resampled like an illegal move
    opponents: [random, gnugo-l1, gnugo-l5, gnugo-l10]
    ladder: [[random, gnugo-l1], [gnugo-l1, gnugo-l10], [gnugo-l5, gnugo-l10]]
    arena_workers: 2
    max_moves: 250
    report: "${oc.env:VW_RUNS,runs}/go/report.md"
data:
  class_path: videoworld.evaluate.go_data.GoEvalData
  init_args:
    data_dir: "${oc.env:VW_DATA,data}/go"
    batch_size: 32
    max_positions: null
    arena_games: 110      # 11 pairings x 10 games, colours alternating
    games_per_batch: 22
