# Action-supervised transformer oracle (Table 2), smoke tier: configs/robot/ar_oracle.yaml shrunk;
# the same sizes and steps as configs/robot/smoke/ar.yaml.
# phrasings of videoworld/envs/tasks.py (held-out phrasings' new words map to <unk>).
seed_everything: 0
trainer:
  accelerator: cpu
  precision: bf16-mixed
  max_steps: 4
  val_check_interval: 4
  check_val_every_n_epoch: null
  limit_val_batches: 2
  num_sanity_val_steps: 0
  enable_model_summary: false
  log_every_n_steps: 2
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
    model: {d_model: 32, n_layers: 2, n_heads: 2, tie_embeddings: true, max_seq_len: 64}
    layout: {domain: robot, frame_vocab: 1000, code_vocab: 1000, H: 2, grid: [4, 4], steps: 2, max_words: 10, words: [block, blue, button, by, close, closed, down, drawer, green, handle, in, it, led, left, light, lightbulb, move, "off", "on", open, pink, press, pull, push, pushing, red, right, switch, the, to, turn, up, yellow]}
    optim: {lr: 1.0e-3, betas: [0.9, 0.98], weight_decay: 0.0, warmup_steps: 2, min_lr_ratio: 0.1}
    gripper_weight: 0.1
    chunk: 2              # the default's action chunking (chunk 8), within the smoke clips' H = 2
    proprio: true
data:
  class_path: videoworld.ar.robot_data.OracleRobotData
  init_args:
    data_dir: "${oc.env:VW_DATA,data}/robot"
    batch_size: 2
    num_workers: 0
    shuffle_buffer: 8
    steps: 2
    chunk: 2
    proprio: true
