# idm: the inverse dynamics model (supplement A): predicted next frame + LDM codes -> action,
# trained on a small labelled subset of the train split (the only stage that reads labels).
# Needs the frames and the LDM export (codes/<split>, mirrored); the LDM checkpoint gives the
# FSQ code table. Where the config sets ar_ckpt (the smoke tiers; Go's CPU default until session
# 24), the AR checkpoint gives the generated next frames and codes that the IDM is fine-tuned and
# scored on. Go's IDM waits for the AR also without them: beside it in `make all`'s lanes, both
# with every thread, they would oversubscribe the cores, and the main job's budget was measured
# with the two in sequence.
# Writes $(RUNS)/idm/checkpoints/best.ckpt and $(RUNS)/idm/idm_metrics.json.
IDM_CKPT := $(RUNS)/idm/checkpoints/best.ckpt
IDM_LDM_CKPT := $(RUNS)/ldm/checkpoints/best.ckpt
IDM_AR_CKPT_go := $(RUNS)/ar/checkpoints/best.ckpt
IDM_AR_CKPT_robot := $(if $(shell grep -Eqs '^ *ar_ckpt: *"' $(CFG)/idm.yaml && echo y),$(RUNS)/ar/checkpoints/best.ckpt)

.PHONY: idm idm-label-curve
idm: $(IDM_CKPT) ## train the IDM on the labelled subset (accuracy in runs/<domain>/idm/idm_metrics.json)
ALL_TARGETS += idm

$(IDM_CKPT): $(CFG)/idm.yaml $(DATA)/codes/train/manifest.json $(DATA)/codes/val/manifest.json $(IDM_LDM_CKPT) $(IDM_AR_CKPT_$(DOMAIN)) | setup
	$(VW) fit --config $(CFG)/idm.yaml

idm-label-curve: $(DATA)/codes/train/manifest.json $(DATA)/codes/val/manifest.json $(IDM_LDM_CKPT) $(IDM_AR_CKPT_$(DOMAIN)) | setup ## IDM accuracy vs label fraction (PNG)
	$(VW) idm label-curve --config $(CFG)/idm.yaml --out $(RUNS)/idm_label_curve
