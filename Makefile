# Two entry points for a fresh machine: `make studio` and `make test`. Both create .venv and install the
# project into it first. torch is pinned to the CPU build these machines carry on disk; a bare `torch`
# would pull a multi-GB CUDA build.
VENV ?= .venv
PYTHON := $(VENV)/bin/python
ARGS ?=

$(VENV)/.installed: pyproject.toml
	python3 -m venv $(VENV)
	$(PYTHON) -m pip install --quiet --upgrade pip
	$(PYTHON) -m pip install --quiet torch==2.13.0
	$(PYTHON) -m pip install --quiet -e '.[test]'
	# numba compiles librosa's kernels on first use (~45 s); pay that once here, not on a user's first song.
	$(PYTHON) -c "import numpy as np; from odoriko_core.conditions import MusicEncoder; \
	  MusicEncoder().encode_waveform(np.random.default_rng(0).random(40960, dtype=np.float32) - 0.5, 20480)"
	touch $@

.PHONY: studio test lint
studio: $(VENV)/.installed
	OMP_WAIT_POLICY=PASSIVE $(PYTHON) launch_studio.py $(ARGS)

# pytest exits 5 when it collects no tests; that is not a failure of the code.
test: $(VENV)/.installed
	OMP_WAIT_POLICY=PASSIVE $(PYTHON) -m pytest $(ARGS); status=$$?; [ $$status -eq 5 ] && status=0; exit $$status

# The formatter's style moves between ruff releases, hence the exact pin in pyproject's test extra.
lint: $(VENV)/.installed
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check $$(git ls-files '*.py')
	$(VENV)/bin/lint-imports
