# idm: the inverse dynamics model (supplement A): predicted next frame + LDM codes -> action,
# trained on a small labelled subset of the train split (the only stage that reads labels).
# Needs the frames and the LDM export (codes/<split>, mirrored); the LDM checkpoint gives the
# FSQ code table. Where the config sets ar_ckpt (the smoke tiers), the AR checkpoint gives the
# generated next frames and codes that the IDM is fine-tuned and scored on, and the IDM waits
# for it; otherwise (Go's CPU default since session 24, the robot's) it trains beside the AR in
# `make all`'s lanes, both with LANE_THREADS (session 25: 10.9 min for the two against 17.9
# one after the other on every thread).
# Writes $(RUNS)/idm/checkpoints/best.ckpt and $(RUNS)/idm/idm_metrics.json.
IDM_CKPT := $(RUNS)/idm/checkpoints/best.ckpt
IDM_LDM_CKPT := $(RUNS)/ldm/checkpoints/best.ckpt
IDM_AR_CKPT := $(if $(shell grep -Eqs '^ *ar_ckpt: *"' $(CFG)/idm.yaml && echo y),$(RUNS)/ar/checkpoints/best.ckpt)

.PHONY: idm idm-label-curve
idm: $(IDM_CKPT) ## train the IDM on the labelled subset (accuracy in runs/<domain>/idm/idm_metrics.json)
ALL_TARGETS += idm

$(IDM_CKPT): $(CFG)/idm.yaml $(DATA)/codes/train/manifest.json $(DATA)/codes/val/manifest.json $(IDM_LDM_CKPT) $(IDM_AR_CKPT) | setup
	$(VW_LANE) fit --config $(CFG)/idm.yaml

idm-label-curve: $(DATA)/codes/train/manifest.json $(DATA)/codes/val/manifest.json $(IDM_LDM_CKPT) $(IDM_AR_CKPT) | setup ## IDM accuracy vs label fraction (PNG)
	$(VW) idm label-curve --config $(CFG)/idm.yaml --out $(RUNS)/idm_label_curve
