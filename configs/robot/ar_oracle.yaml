# Action-supervised transformer oracle (Table 2), robot CPU default: the AR backbone and budget, trained
# on the expert actions of every training episode (videoworld/ar/oracle.py); K = 3 frame-only steps.
# phrasings of videoworld/envs/tasks.py (held-out phrasings' new words map to <unk>).
# 1200 steps of batch 16 (19,200 windows, ~0.36 passes over the 53,518 training steps of the
# 1152-episode recipe; 1.4 passes over the 288 episodes of session 4): the three robot
# transformers share the 90-minute main-job budget with the closed-loop rollouts.
# chunk 8 (session 7): the head regresses each step's next 8 actions (ACT's action chunking) and
# the closed loop executes their temporal ensemble. The eval stage's 72 rollouts, oracle only,
# 1200 steps each (`videoworld test --config configs/robot/eval.yaml --model.init_args.agents
# '[oracle]' ...`): chunk 1 29.2% (seed 0, session 6's main job) and 18.1% (seed 1); chunk 4
# 26.4% (seed 0); chunk 8 36.1% (seed 0) and 38.9% (seed 1). Pooled, chunk 8 54 of 144 against
# chunk 1 34 of 144.
# proprio (session 8, off): the robot state at each of the K steps too (CALVIN robot_obs), as
# the IDM of VideoWorld and video-only now reads it at x_t. Oracle-only evals, chunk 8: 29.2%
# (seed 0) and 33.3% (seed 1), against 36.1% and 38.9% without; Push fell to 2 of 48 (10 of 48
# without). A state history lets a cloned policy read its last action off the state and copy it
# (the "copycat" failure of behaviour cloning with histories) instead of finding the block in
# the frame. proprio_history false (session 10): the state of the current step only.
# Oracle-only evals, two seeds each on that session's tokenizer: 41.7% and 38.9% (Push 9 of 48)
# against 36.1% and 43.1% without the state (Push 9 of 48): it takes back what the state history
# lost, and no more. Off, so the oracle stays the strongest reference (at equal success, the
# simpler one).
# session 13: at this budget the simulator's exact state does no better than the tokens: a
# state-input MLP with the same chunking, 1200 steps of batch 16, reaches 25-40%; 10,000-20,000
# steps of batch 256 reach 76-96% (benchmarks/robot_state_bc.py, docs/BENCHMARKS.md).
seed_everything: 0
trainer:
  accelerator: cpu
  precision: bf16-mixed
  max_steps: 1200
  val_check_interval: 300
  check_val_every_n_epoch: null
  limit_val_batches: 20
  num_sanity_val_steps: 0
  log_every_n_steps: 20
  gradient_clip_val: 1.0
  enable_progress_bar: false
  logger:
    class_path: lightning.pytorch.loggers.TensorBoardLogger
    init_args: {save_dir: "${oc.env:VW_RUNS,runs}/robot", name: ar_oracle, version: ""}
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args:
        dirpath: "${oc.env:VW_RUNS,runs}/robot/ar_oracle/checkpoints"
        filename: best
        monitor: val/loss
        save_last: true
        enable_version_counter: false
model:
  class_path: videoworld.ar.oracle.OracleModule
  init_args:
    model: {d_model: 192, n_layers: 4, n_heads: 3, tie_embeddings: true, max_seq_len: 256}
    layout: {domain: robot, frame_vocab: 1000, code_vocab: 4096, H: 9, grid: [8, 8], steps: 3, max_words: 10, words: [block, blue, button, by, close, closed, down, drawer, green, handle, in, it, led, left, light, lightbulb, move, "off", "on", open, pink, press, pull, push, pushing, red, right, switch, the, to, turn, up, yellow]}
    optim: {lr: 1.0e-3, betas: [0.9, 0.98], weight_decay: 0.0, warmup_steps: 100, min_lr_ratio: 0.1}
    gripper_weight: 0.1
    chunk: 8
    proprio: false        # the robot state too (see above: worse with its history, equal without)
    proprio_history: true # with proprio: every step's state (false: the current step's only)
    ensemble_decay: 0.01
    action_space: relative  # 'target' (CALVIN's absolute xyz) did worse: 6.9% against 36.1% (BENCHMARKS, session 12)
data:
  class_path: videoworld.ar.robot_data.OracleRobotData
  init_args:
    data_dir: "${oc.env:VW_DATA,data}/robot"
    batch_size: 16
    num_workers: 0
    shuffle_buffer: 2000
    steps: 3
    chunk: 8
    proprio: false
    action_space: relative
