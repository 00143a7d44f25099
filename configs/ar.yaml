# AR transformer (VideoWorld, paper Sec. 3.3), CPU default: 2500 steps, 13.3 min at one thread
# in `make all`'s lane with bf16 attention (session 41; 14.2 min in fp32, session 40).
# Vocabulary sizes, H and grid match configs/tokenizer.yaml (240 ids, 8x8 tokens at 64 px) and
# configs/ldm.yaml (4096 codes, H=5): sequences of 139 ids (tests check the match).
# Deviations from Table A.1 for the short CPU run: lr 1e-3, 100 warm-up steps, 2500 steps,
# batch 32 (the paper: 3e-5, 3e4 warm-up, 1e6 steps, batch 256). 2500 steps since session 40
# (1000 before): 4.3 passes over the 18,740 train clips; session 36's longer fit memorised them
# past ~4000 steps. Both ARs get the same steps, as issue 8's baseline asks. In session 40's
# `make all` (docs/BENCHMARKS.md, "Go main job") VideoWorld's Best-Action of the move played
# rose 7.1 -> 10.3% (its legal first try fell 98.3 -> 95.7%) and video-only's 9.2 -> 18.6%.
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
    # cpu_attention bf16 (session 41; the model's default is fp32): attention's products and
    # softmax in bf16 under autocast, training only (the agent, without autocast, runs the fp32
    # kernel either way). At 2500 steps, 3 seeds each, the agent's figures were the same within
    # the seeds' spread (legal 97.6 / 98.3 / 97.6% against fp32's 95.7 / 98.9 / 97.5,
    # Best-Action 10.5 / 9.9 / 8.5% against 10.3 / 10.1 / 9.3), and a one-thread fit in the lanes
    # took 18-20% less time (docs/BENCHMARKS.md, "AR transformer", session 41). At 1000 steps
    # session 32 had seen the legal rate fall in 3 seeds of 3 (by 0.1-4.0 points).
    model: {d_model: 192, n_layers: 4, n_heads: 3, tie_embeddings: true, max_seq_len: 160, cpu_attention: bf16}
    layout: {domain: go, frame_vocab: 240, code_vocab: 4096, H: 5, grid: [8, 8]}
    optim: {lr: 1.0e-3, betas: [0.9, 0.98], weight_decay: 0.0, warmup_steps: 100, min_lr_ratio: 0.1}
    predict: codes+video
    ldm: codes
    constrained_loss: true
    # code_weight: the code targets' loss weight (1: the plain mean over all 69 targets). 8 gave
    # the codes 16.2% teacher-forced (13.1% at 1) but the frames 89.9% (91.4%), and the agent
    # Best-Action 10.6% (12.1%) with 69% passes (45%) on 256 test positions (session 31)
    code_weight: 1.0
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
    ldm: codes
