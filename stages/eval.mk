# eval: closed-loop evaluation of the trained agents (Go: offline metrics + arena + report).
EVAL_REPORT := $(RUNS)/report.md
.PHONY: eval
eval: $(EVAL_REPORT) ## evaluate DOMAIN's agents and write runs/<domain>/report.md
ALL_TARGETS += eval

ifeq ($(DOMAIN),go)
$(EVAL_REPORT): $(CFG)/eval.yaml $(AR_CKPT) $(AR_VIDEO_ONLY_CKPT) $(IDM_CKPT) $(LDM_CKPT_BEST) | setup
	$(VW) test --config $(CFG)/eval.yaml
else
$(EVAL_REPORT): $(CFG)/eval.yaml $(AR_CKPT) $(IDM_CKPT) | setup
	$(VW) test --config $(CFG)/eval.yaml
endif
