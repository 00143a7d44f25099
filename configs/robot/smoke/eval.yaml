# Robot evaluation, smoke tier: configs/robot/eval.yaml shrunk (one task, 2 rollouts of 6 steps;
# the tests pass their own checkpoints through VW_RUNS).
seed_everything: 0
trainer:
  accelerator: cpu
  devices: 1
  precision: 32-true
  logger:
    class_path: lightning.pytorch.loggers.TensorBoardLogger
    init_args: {save_dir: "${oc.env:VW_RUNS,runs}/robot", name: eval, version: ""}
  enable_checkpointing: false
  enable_model_summary: false
  enable_progress_bar: false
model:
  class_path: videoworld.evaluate.robot_module.RobotEvalModule
  init_args:
    agents: [expert, oracle, video-only, videoworld, random]
    ar_ckpt: "${oc.env:VW_RUNS,runs}/robot/ar/checkpoints/best.ckpt"
    video_only_ckpt: "${oc.env:VW_RUNS,runs}/robot/ar_video_only/checkpoints/best.ckpt"
    oracle_ckpt: "${oc.env:VW_RUNS,runs}/robot/ar_oracle/checkpoints/best.ckpt"
    idm_ckpt: "${oc.env:VW_RUNS,runs}/robot/idm/checkpoints/best.ckpt"
    ldm_ckpt: "${oc.env:VW_RUNS,runs}/robot/ldm/checkpoints/best.ckpt"
    tokenizer_ckpt: "${oc.env:VW_RUNS,runs}/robot/tokenizer/checkpoints/best.ckpt"
    max_steps: 6
    videos_per_group: 1
    temperature: 0.0
    report: "${oc.env:VW_RUNS,runs}/robot/report.md"
data:
  class_path: videoworld.evaluate.robot_data.RobotEvalData
  init_args:
    data_dir: "${oc.env:VW_DATA,data}/robot"
    rollouts_per_task: 2
    rollouts_per_batch: 2
    instruction_splits: [train, heldout]
    first_seed: 100000000
    tasks: [open_drawer]
