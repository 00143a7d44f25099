# IDM (supplement A), CPU default: predicted next frame (+ current frame) and H LDM codes -> Go move.
# Only stage that reads labels: a labelled subset of the train games (data.label_fraction /
# data.label_games), validation on the whole val split. Metrics: runs/go/idm/idm_metrics.json.
seed_everything: 0
trainer:
  accelerator: cpu
  precision: 32-true
  max_steps: 1000
  check_val_every_n_epoch: null
  val_check_interval: 250
  log_every_n_steps: 20
  logger:
    class_path: lightning.pytorch.loggers.TensorBoardLogger
    init_args: {save_dir: "${oc.env:VW_RUNS,runs}/go", name: idm, version: ""}
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args:
        dirpath: "${oc.env:VW_RUNS,runs}/go/idm/checkpoints"
        filename: best
        monitor: val/loss
        save_last: true
        enable_version_counter: false
model:
  class_path: videoworld.idm.module.IDMModule
  init_args:
    domain: go
    ldm_ckpt: "${oc.env:VW_RUNS,runs}/go/ldm/checkpoints/best.ckpt"
    ar_ckpt: "${oc.env:VW_RUNS,runs}/go/ar/checkpoints/best.ckpt"  # its generated inputs (issue 7)
    generated_fraction: 0.5  # share of each training batch with the AR's next frame and codes
    # consistent (session 23): a generated row counts only where the AR's move code z^1 is the
    # true clip's, so its frame shows the move it is labelled with. With `label` (every row, the
    # true move) the IDM learned to guess moves from x_t where the AR drew another: a policy of
    # its own, from labels. On session 22's checkpoints, IDM seeds 0 / 1, offline eval:
    #   label:      VideoWorld Best-Action 9.4 / 11.8%, video-only 8.0 / 13.3%, legal 90.2 / 97.5%
    #   consistent: VideoWorld Best-Action 11.8 / 11.5%, video-only 6.7 / 6.7%, legal 99.9 / 98.9%
    # (docs/BENCHMARKS.md, "Go main job", session 23)
    generated_target: consistent
    fsq_levels: [4, 4, 4, 4, 4, 4]  # fallback only: the LDM checkpoint's levels win
    board_size: 9
    stack_current: true      # x_t stacked before x_{t+1}: 6 input channels
    coord_channels: false    # CoordConv maps (not in the paper; no gain measured at 200 steps)
    input_size: 64           # frames resized for the CPU (a 9x9 board needs ~7 px per point)
    width: 512
    hidden: 512
    lr: 1.0e-3               # the paper: 1e-4 for 1M steps; the CPU budget is ~1k steps
    weight_decay: 0.01
data:
  class_path: videoworld.idm.data.IDMData
  init_args:
    data_dir: "${oc.env:VW_DATA,data}/go"
    domain: go
    batch_size: 32
    num_workers: 0
    shuffle_buffer: 1000
    label_fraction: 0.2      # share of train games with labels ("few labels")
    label_games: null
    seed: 0
