# ar: the auto-regressive transformer (paper Sec. 3.3) on frame tokens + LDM codes, and the
# video-only transformer baseline (ldm: none, frame tokens only; paper Table 1).
#   in:  $(DATA)/tokens/{train,val}/ (tokenizer export), $(DATA)/codes/{train,val}/ (LDM export),
#        and the frozen tokenizer checkpoint that made the tokens (image strips)
#   out: $(AR_CKPT), $(AR_VIDEO_ONLY_CKPT) (and last.ckpt), TensorBoard events and metrics.json
#        in $(RUNS)/ar/ and $(RUNS)/ar_video_only/
AR_CKPT := $(RUNS)/ar/checkpoints/best.ckpt
AR_VIDEO_ONLY_CKPT := $(RUNS)/ar_video_only/checkpoints/best.ckpt
AR_TOKENS := $(DATA)/tokens/train/manifest.json $(DATA)/tokens/val/manifest.json
AR_CODES := $(DATA)/codes/train/manifest.json $(DATA)/codes/val/manifest.json
# the smoke configs are sized for the tests' toy clips (H=2); on the smoke tier's Go data, H is the
# one its frames manifest records (evaluated only when a recipe runs)
AR_ARGS_smoke = --model.init_args.layout.H $(shell $(PY) -c "import json; print(json.load(open('$(FRAMES)'))['H'])")
AR_ARGS = $(AR_ARGS_$(TIER))

.PHONY: ar ar_video_only
ar: $(AR_CKPT) ## train the AR transformer (VideoWorld: codes + next frame)
ar_video_only: $(AR_VIDEO_ONLY_CKPT) ## train the video-only transformer baseline (no LDM codes)
ALL_TARGETS += ar ar_video_only

$(AR_CKPT): $(CFG)/ar.yaml $(AR_TOKENS) $(AR_CODES) | setup
	$(VW_LANE) fit --config $(CFG)/ar.yaml $(AR_ARGS)

$(AR_VIDEO_ONLY_CKPT): $(CFG)/ar_video_only.yaml $(AR_TOKENS) | setup
	$(VW_LANE) fit --config $(CFG)/ar_video_only.yaml $(AR_ARGS)
