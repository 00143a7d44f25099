# Paper tier, VideoWorld AR transformer 150M: 8 GPUs, Table A.1 (AdamW lr 3e-5, betas 0.9/0.98, wd 0,
# warm-up 3e4 then linear decay over 1e6 steps, batch 256), joint-vocabulary softmax as the release;
# 256 px frames, 4x4 tokens, FSQ [8,8,8,5,5,5] for tokenizer and LDM, H=5 (paper's best for Go).
# 150M counts the transformer blocks (embeddings and head excluded).
seed_everything: 0
trainer:
  accelerator: gpu
  devices: 8
  strategy: ddp
  precision: bf16-mixed
  max_steps: 1000000
  val_check_interval: 10000
  check_val_every_n_epoch: null
  limit_val_batches: 50
  log_every_n_steps: 100
  gradient_clip_val: 1.0
  enable_progress_bar: false
  logger:
    class_path: lightning.pytorch.loggers.TensorBoardLogger
    init_args: {save_dir: "${oc.env:VW_RUNS,runs}/go", name: ar, version: ""}
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args:
        dirpath: "${oc.env:VW_RUNS,runs}/go/ar/checkpoints"
        filename: best
        monitor: val/loss
        save_last: true
        enable_version_counter: false
model:
  class_path: videoworld.ar.module.ARModule
  init_args:
    model: {d_model: 1024, n_layers: 12, n_heads: 16, tie_embeddings: false, max_seq_len: 64}
    layout: {domain: go, frame_vocab: 64000, code_vocab: 64000, H: 5, grid: [4, 4]}
    optim: {lr: 3.0e-5, betas: [0.9, 0.98], weight_decay: 0.0, warmup_steps: 30000, min_lr_ratio: 0.0}
    predict: codes+video
    ldm: codes
    constrained_loss: false
    tokenizer_ckpt: "${oc.env:VW_RUNS,runs}/go/tokenizer/checkpoints/best.ckpt"
    image_every_n_steps: 5000
    num_images: 4
    gen_val_batches: 2
data:
  class_path: videoworld.ar.data.ARData
  init_args:
    data_dir: "${oc.env:VW_DATA,data}/go"
    batch_size: 32  # per GPU: 8 x 32 = 256 (Table A.1, Go)
    num_workers: 4
    shuffle_buffer: 10000
    ldm: codes
