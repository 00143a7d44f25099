# ldm (supplement Alg. 1): fit the Latent Dynamics Model on DOMAIN's frames -> best.ckpt (its last
# validation writes $(LDM_RUN)/ldm_evidence.json and the codes' PCA figure); then export code
# shards mirroring the frames shards for every split ($(DATA)/codes/<split>/, codes.npy int16 [H]).
LDM_RUN := $(RUNS)/ldm
LDM_CKPT_BEST := $(LDM_RUN)/checkpoints/best.ckpt
CODES := $(foreach split,$(SPLITS),$(DATA)/codes/$(split)/manifest.json)
# the smoke config is sized for the tests' toy clips (32 px, H=2); the smoke tier's Go data is
# 64 px with H=5 and a board reader, so take H and the image size from the data's manifest there
LDM_MANIFEST_FIELD = $(shell $(PY) -c "import json; print(json.load(open('$(FRAMES)'))['$(1)'])")
LDM_ARGS_smoke = --model.init_args.H $(call LDM_MANIFEST_FIELD,H) \
  --model.init_args.image_size $(call LDM_MANIFEST_FIELD,image_size) \
  $(if $(filter go,$(DOMAIN)),--model.init_args.board_reader videoworld.go.render:read_board)
LDM_ARGS = $(LDM_ARGS_$(TIER))

.PHONY: ldm
ldm: $(CODES) ## fit the latent dynamics model, write its evidence, export code shards
ALL_TARGETS += ldm

$(LDM_CKPT_BEST): $(CFG)/ldm.yaml $(FRAMES) | setup
	$(VW_LANE) fit --config $(CFG)/ldm.yaml $(LDM_ARGS)
	@$(PY) -c "import json; e = json.load(open('$(LDM_RUN)/ldm_evidence.json')); \
	  print('ldm evidence: mse_ratio %.3f' % e['mse_ratio'], 'next_board', e.get('next_board', {}).get('accuracy'))"

$(DATA)/codes/%/manifest.json: $(LDM_CKPT_BEST) $(FRAMES)
	$(VW_LANE) predict --config $(CFG)/ldm.yaml $(LDM_ARGS) --ckpt_path $(LDM_CKPT_BEST) --data.init_args.predict_split $*
