# ar_oracle: the action-supervised transformer oracle of the paper's Table 2 (robot only): the AR
# backbone and budget trained on the expert actions of every training episode (videoworld/ar/oracle.py).
#   in:  $(DATA)/tokens/{train,val}/ (tokenizer export) and $(DATA)/frames/*/meta.json (actions)
#   out: $(AR_ORACLE_CKPT) (and last.ckpt), TensorBoard events and metrics.json in $(RUNS)/ar_oracle/
# The robot evaluation ($(EVAL_REPORT)) also waits for the oracle and the video-only transformer.
ifeq ($(DOMAIN),robot)
AR_ORACLE_CKPT := $(RUNS)/ar_oracle/checkpoints/best.ckpt

.PHONY: ar_oracle
ar_oracle: $(AR_ORACLE_CKPT) ## train the action-supervised transformer oracle (robot baseline)
ALL_TARGETS += ar_oracle

$(AR_ORACLE_CKPT): $(CFG)/ar_oracle.yaml $(AR_TOKENS) | setup
	$(VW_LANE) fit --config $(CFG)/ar_oracle.yaml

$(EVAL_REPORT): $(AR_ORACLE_CKPT) $(AR_VIDEO_ONLY_CKPT)
endif
