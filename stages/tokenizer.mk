# tokenizer (paper Sec. 3.1): fit the frame tokenizer on DOMAIN's frames -> best.ckpt; measure it
# on the val split (tokenizer_quality.json: Go board reading, PSNR, SSIM, codebook usage); export
# token shards mirroring the frames shards for every split ($(DATA)/tokens/<split>/, tokens.npy).
TOKENIZER_RUN := $(RUNS)/tokenizer
TOKENIZER_CKPT := $(TOKENIZER_RUN)/checkpoints/best.ckpt
TOKENIZER_QUALITY := $(TOKENIZER_RUN)/tokenizer_quality.json
TOKENS := $(foreach split,$(SPLITS),$(DATA)/tokens/$(split)/manifest.json)

.PHONY: tokenizer
tokenizer: $(TOKENIZER_QUALITY) $(TOKENS) ## fit the frame tokenizer, measure it, export token shards
ALL_TARGETS += tokenizer

$(TOKENIZER_CKPT): $(CFG)/tokenizer.yaml $(FRAMES) | setup
	$(VW_LANE) fit --config $(CFG)/tokenizer.yaml

# the quality JSON of the best checkpoint (fit leaves the one of its last validation), on the whole
# val split: the fit's validations may read a part of it (limit_val_batches)
$(TOKENIZER_QUALITY): $(TOKENIZER_CKPT)
	$(VW_LANE) validate --config $(CFG)/tokenizer.yaml --ckpt_path $< --trainer.limit_val_batches 1.0
	@$(PY) -c "import json; q = json.load(open('$@')); print('tokenizer quality:', q['passes'], q.get('go'))"

$(DATA)/tokens/%/manifest.json: $(TOKENIZER_CKPT) $(FRAMES)
	$(VW_LANE) predict --config $(CFG)/tokenizer.yaml --ckpt_path $(TOKENIZER_CKPT) --data.init_args.predict_split $*
