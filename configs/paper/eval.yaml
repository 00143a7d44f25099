# Go evaluation stage, paper tier (paper Sec. 5.1, Table 1): the default's offline metrics and
# arena at scale. One GPU: the test positions (256 px renders of the same 721) run on the
# trainer's device; each arena worker loads its own copy of the agents on `arena_device`, and
# GNU Go (the opponent and referee) runs on the node's CPU cores. `make eval TIER=paper`.
# 100 games a pairing (50 with each colour), ten times the CPU default's. Not run yet on a GPU
# in this project (no device was lent when it was written).
seed_everything: 0
trainer:
  accelerator: gpu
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
    tokenizer_ckpt: "${oc.env:VW_RUNS,runs}/go/tokenizer/checkpoints/best.ckpt"
    video_only_ckpt: "${oc.env:VW_RUNS,runs}/go/ar_video_only/checkpoints/best.ckpt"
    idm_ckpt: "${oc.env:VW_RUNS,runs}/go/idm/checkpoints/best.ckpt"
    ldm_ckpt: "${oc.env:VW_RUNS,runs}/go/ldm/checkpoints/best.ckpt"
    mover: idm
    max_retries: 8
    resample_pass: true
    branch: 0
    eye_guard: false
    symmetries: 8          # as the CPU default (configs/eval.yaml says why)
    opponents: [random, gnugo-l1, gnugo-l5, gnugo-l10]
    ladder: [[random, gnugo-l1], [gnugo-l1, gnugo-l10], [gnugo-l5, gnugo-l10]]
    arena_workers: 8       # GNU Go level 10 takes a CPU core per game
    arena_device: cuda
    max_moves: 250
    report: "${oc.env:VW_RUNS,runs}/go/report.md"
data:
  class_path: videoworld.evaluate.go_data.GoEvalData
  init_args:
    data_dir: "${oc.env:VW_DATA,data}/go"
    batch_size: 64
    num_workers: 4
    max_positions: null
    arena_games: 1100      # 11 pairings x 100 games, colours alternating
    games_per_batch: 88
