# Video-only transformer baseline (paper Table 1, 'Transformer, video'): the AR stage with
# ldm: none, so sequences hold frame tokens only. Same trainer and sizes as configs/ar.yaml.
# Vocabulary sizes, H and grid match configs/tokenizer.yaml (240 ids, 8x8 tokens at 64 px) and
# configs/ldm.yaml (4096 codes, H=5): sequences of 139 ids (tests check the match).
# Deviations from Table A.1 for the short CPU run: lr 1e-3, 100 warm-up steps, 2500 steps,
# batch 32 (the paper: 3e-5, 3e4 warm-up, 1e6 steps, batch 256). The steps (2500 since session
# 40) and cpu_attention (bf16 since session 41) follow configs/ar.yaml, whose comments give why:
# both ARs get the same budget, as issue 8's baseline asks.
seed_everything: 0
trainer:
  accelerator: cpu
  precision: bf16-mixed
  max_steps: 2500
  val_check_interval: 500
  check_val_every_n_epoch: null
  limit_val_batches: 20
  log_every_n_steps: 20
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
    model: {d_model: 192, n_layers: 4, n_heads: 3, tie_embeddings: true, max_seq_len: 160, cpu_attention: bf16}
    layout: {domain: go, frame_vocab: 240, code_vocab: 4096, H: 5, grid: [8, 8]}
    optim: {lr: 1.0e-3, betas: [0.9, 0.98], weight_decay: 0.0, warmup_steps: 100, min_lr_ratio: 0.1}
    predict: video
    ldm: none
    constrained_loss: true
    compile: true  # torch.compile of the training loss (session 20: the main job's critical path)
    tokenizer_ckpt: "${oc.env:VW_RUNS,runs}/go/tokenizer/checkpoints/best.ckpt"
    image_every_n_steps: 500
    num_images: 4
    gen_val_batches: 2
data:
  class_path: videoworld.ar.data.ARData
  init_args:
    data_dir: "${oc.env:VW_DATA,data}/go"
    batch_size: 32
    num_workers: 1
    shuffle_buffer: 2000
    ldm: none
