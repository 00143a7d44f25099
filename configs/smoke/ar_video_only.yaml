# Video-only transformer baseline (ldm: none), smoke tier: configs/ar_video_only.yaml shrunk.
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
    init_args: {save_dir: "${oc.env:VW_RUNS,runs}/go", name: ar_video_only, version: ""}
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args:
        dirpath: "${oc.env:VW_RUNS,runs}/go/ar_video_only/checkpoints"
        filename: best
        monitor: val/loss
        save_last: true
        enable_version_counter: false
model:
  class_path: videoworld.ar.module.ARModule
  init_args:
    model: {d_model: 32, n_layers: 2, n_heads: 2, tie_embeddings: true, max_seq_len: 160}
    layout: {domain: go, frame_vocab: 240, code_vocab: 1000, H: 2, grid: [8, 8]}
    optim: {lr: 1.0e-3, betas: [0.9, 0.98], weight_decay: 0.0, warmup_steps: 2, min_lr_ratio: 0.1}
    predict: video
    ldm: none
    constrained_loss: true
    tokenizer_ckpt: "${oc.env:VW_RUNS,runs}/go/tokenizer/checkpoints/best.ckpt"
    image_every_n_steps: 2
    num_images: 2
    gen_val_batches: 1
data:
  class_path: videoworld.ar.data.ARData
  init_args:
    data_dir: "${oc.env:VW_DATA,data}/go"
    batch_size: 2
    num_workers: 0
    shuffle_buffer: 8
    ldm: none
