# setup: the virtual environment, torch first (CPU wheel here), the package, GNU Go.
# GPU users: create .venv and install their CUDA torch build first, e.g.
#   python3 -m venv .venv && .venv/bin/pip install torch --index-url <your CUDA wheel index>
# then `make setup TORCH_SPEC=torch` keeps it (any torch>=2.4 satisfies the package).
GNUGO := $(shell command -v gnugo 2>/dev/null || ls /usr/games/gnugo 2>/dev/null)

.PHONY: setup
setup: $(STAMP) ## create .venv, install torch, the package and GNU Go (idempotent)

# The venv is a target of its own (pyvenv.cfg: bin/python is a symlink whose mtime is
# the system interpreter's), so a deleted or broken .venv is rebuilt and reinstalled.
$(VENV)/pyvenv.cfg:
	$(PYTHON) -m venv --clear $(VENV)

$(STAMP): pyproject.toml $(VENV)/pyvenv.cfg
	@test -x $(PY) || $(PYTHON) -m venv --clear $(VENV)
	@$(PY) -c "import torch" 2>/dev/null || $(VENV)/bin/pip install -q "$(TORCH_SPEC)"
	$(VENV)/bin/pip install -q -e '.[dev]'
	@if [ -z "$(GNUGO)" ]; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    (apt-get install -y -qq gnugo >/dev/null 2>&1 || (apt-get update -qq && apt-get install -y -qq gnugo)) \
	      || { echo "setup: installing GNU Go failed; run: sudo apt-get install -y gnugo"; exit 1; }; \
	  else echo "setup: GNU Go is missing; run: sudo apt-get install -y gnugo (then make setup)"; exit 1; fi; \
	fi
	@touch $@
