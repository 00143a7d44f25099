# Tokenizer, paper tier: the release's shape (256 px frames, six downsamples -> 4x4 = 16 tokens,
# FSQ levels [8,8,8,5,5,5] = 64,000 ids) trained on 8 GPUs with DDP and bf16. The release ships
# weights only; the losses and schedule here are VQGAN's (L1 + hinge GAN with adaptive weight,
# discriminator from step 20k, AdamW betas (0.5, 0.9)). Not run in this repository.
seed_everything: 0
trainer:
  accelerator: gpu
  devices: 8
  strategy: ddp
  precision: bf16-mixed
  max_steps: 100000
  val_check_interval: 5000
  check_val_every_n_epoch: null
  limit_val_batches: 200
  log_every_n_steps: 50
  gradient_clip_val: 1.0
  logger:
    class_path: lightning.pytorch.loggers.TensorBoardLogger
    init_args: {save_dir: "${oc.env:VW_RUNS,runs}/go", name: tokenizer, version: ""}
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args:
        dirpath: "${oc.env:VW_RUNS,runs}/go/tokenizer/checkpoints"
        filename: best
        monitor: val/loss
        save_last: true
        enable_version_counter: false
    - class_path: videoworld.data.export.MirrorShardWriter
      init_args: {output: tokens, source: frames, recipe: tokenizer export}
model:
  class_path: videoworld.tokenizer.module.TokenizerModule
  init_args:
    image_size: 256
    grid: 4
    levels: [8, 8, 8, 5, 5, 5]
    channels: 64
    channel_mult: [1, 1, 2, 2, 4, 4]
    num_res_blocks: 2
    norm_groups: 32
    recon_loss: l1
    adv_weight: 0.1
    adv_start_step: 20000
    disc_channels: 64
    disc_layers: 3
    lr: 1.0e-4
    weight_decay: 0.0
    betas: [0.5, 0.9]
    warmup_steps: 2000
    min_lr_ratio: 0.1
    image_every_n_steps: 2000
    num_images: 8
    board_reader: "videoworld.go.render:read_board"
data:
  class_path: videoworld.tokenizer.data.TokenizerData
  init_args:
    data_dir: "${oc.env:VW_DATA,data}/go"
    batch_size: 8
    frames_per_clip: 2
    go_symmetry: true
    num_workers: 6
    shuffle_buffer: 5000
