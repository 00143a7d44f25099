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

.PHONY: ar ar_video_only
ar: $(AR_CKPT) ## train the AR transformer (VideoWorld: codes + next frame)
ar_video_only: $(AR_VIDEO_ONLY_CKPT) ## train the video-only transformer baseline (no LDM codes)
ALL_TARGETS += ar ar_video_only

$(AR_CKPT): $(CFG)/ar.yaml $(AR_TOKENS) $(AR_CODES) | setup
	$(VW) fit --config $(CFG)/ar.yaml

$(AR_VIDEO_ONLY_CKPT): $(CFG)/ar_video_only.yaml $(AR_TOKENS) | setup
	$(VW) fit --config $(CFG)/ar_video_only.yaml
