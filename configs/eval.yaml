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
    # both ARs' tokenizer, named here: an AR keeps the path it had at fit time, often relative
    tokenizer_ckpt: "${oc.env:VW_RUNS,runs}/go/tokenizer/checkpoints/best.ckpt"
    video_only_ckpt: "${oc.env:VW_RUNS,runs}/go/ar_video_only/checkpoints/best.ckpt"
    idm_ckpt: "${oc.env:VW_RUNS,runs}/go/idm/checkpoints/best.ckpt"
    ldm_ckpt: "${oc.env:VW_RUNS,runs}/go/ldm/checkpoints/best.ckpt"
    # Offline, Best-Action and Action-Value score the move the agent plays (its retries
    # included); the figures quoted below, from sessions before 39, are of its first proposal
    # (`best_action_first_pct` in eval.json), pass included.
    # mover: idm (the paper's IDM on the generated frame and codes), reader (the release's pixel
    # reader) or likelihood (session 30: every legal move ranked by the AR's log P(z^1) of its
    # move code, named by the frozen LDM from the frame after the move; VideoWorld only, no
    # ensemble). On session 30's main-job checkpoints (`benchmarks/go_choice.py offline --agents
    # likelihood idm:0:8`, the first 256 test positions) likelihood gave legal 52.7%, Best-Action
    # 6.3%, Action-Value 8.1%, against 97.3 / 12.1 / 16.9% for the IDM with 8 symmetries; and 0 of
    # 10 wins against random (`go_choice random`) at max_retries 8 and at 4096 (every legal move
    # a candidate). The AR's own policy over z^1 is weaker than the IDM's reading of its frames.
    mover: idm
    max_retries: 8
    resample_pass: true   # a proposed pass is resampled like an illegal move
    # branch (session 10): pool the IDM's moves over the AR's 8 most likely move codes z^1, each
    # decoded greedily, weighted by P(z^1); retries are the pooled ranking's next moves. On the
    # 721 test positions (one thread): legal 80.2 -> 90.6%, Best-Action 9.4 -> 10.3%,
    # Action-Value 12.8 -> 16.4%, passes 25.8 -> 19.6% against greedy (branch 0); branch 16 gives
    # the same (90.7 / 10.4%). Against random it changes nothing (0 and 1 of 10 wins). The
    # video-only agent has no move code to branch on and stays greedy. Off since session 18:
    # the symmetries below pool 8 copies at the same cost and do better. With them (session 36,
    # session 34's checkpoints, 721 positions): branch 4 gives legal 98.3 -> 99.2% (6 illegal
    # first proposals, the floor allows 7), Best-Action 11.2 -> 12.9%, but 4x the time a move
    # (p50 204 -> 804 ms, one thread; 602-619 ms since session 37's branches share x_t's
    # forward pass), which the 60-minute budget does not hold (BENCHMARKS).
    branch: 0
    # eye_guard (session 16): refuse a candidate that fills one of the agent's own single-point
    # eyes, the random player's rule. A Go rule of thumb, not learned from video, so it is off.
    # Against random (main job's checkpoints, `benchmarks/go_choice.py random`): 0 of 10 wins
    # with it at max_retries 8, 0 of 10 with max_retries 81 alone, 7 of 20 with both (the agent
    # then passes only when no legal non-eye move is left). Session 37, the same setting: 7 of 20
    # for session 34's main job, 29 of 40 with session 36's AR trained 4x longer (33 of 40 with
    # branch 4 too).
    eye_guard: false
    # symmetries (session 18): average each move's probabilities over the first n of the board's
    # 8 symmetries (the frame turned in pixels, each copy through AR and IDM, mapped back; a
    # test-time ensemble, no labels); the retries are the averaged ranking's next moves. The
    # eval stage on the same main-job checkpoints (`runs/go` of this checkout), branch 0 with 8
    # symmetries against branch 8 alone: VideoWorld legal 90.6 -> 95.4%, Best-Action 10.3 ->
    # 12.1%, Action-Value 16.4 -> 18.1%, legal in games 55.2 -> 67.0%; video-only legal 94.0 ->
    # 99.3%, Best-Action 8.9 -> 8.2%; still no game won. The stage took 14.6 min (15.8 before,
    # from its files' times; likely because the video-only agent no longer samples 8 retries for
    # each proposed pass). Branch 8 with 8 symmetries does better offline (98.4% legal on the
    # first 256 positions) but costs 9.5x the time a position (docs/BENCHMARKS.md, "Go main
    # job", session 18).
    symmetries: 8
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
