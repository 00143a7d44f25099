# Tokenizer, smoke tier: the CPU default shrunk to seconds (tests and `make all TIER=smoke`).
# Same code path and frame size as configs/tokenizer.yaml (64 px Go boards -> 8x8 tokens), a
# narrow network and 20 steps. The tests run it on the 32 px toy clips of tests/conftest.py with
# --model.init_args.image_size 32 --model.init_args.grid 4 (same three downsamples).
seed_everything: 0
trainer:
  accelerator: cpu
  devices: 1
  precision: 32-true
  max_steps: 20
  val_check_interval: 20
  check_val_every_n_epoch: null
  limit_val_batches: 2
  num_sanity_val_steps: 0
  log_every_n_steps: 5
  enable_progress_bar: false
  enable_model_summary: false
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
    image_size: 64
    grid: 8
    levels: [8, 6, 5]
    channels: 16
    channel_mult: [1, 2, 2]
    num_res_blocks: 1
    norm_groups: 8
    recon_loss: l1
    adv_weight: 0.0
    lr: 0.003
    warmup_steps: 5
    image_every_n_steps: 10
    num_images: 4
data:
  class_path: videoworld.tokenizer.data.TokenizerData
  init_args:
    data_dir: "${oc.env:VW_DATA,data}/go"
    batch_size: 2
    num_workers: 0
    shuffle_buffer: 8
