# Quick start: `make run` (the main job) and `make test` (the test suite).
# Each sets up its own virtual environment in .venv on first use.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: run test bench lint clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	# the CPU build of torch on this machine's disk; a plain `torch` would fetch CUDA (GBs)
	$(PY) -m pip install --quiet torch==2.13.0 || echo "torch==2.13.0 unavailable: the RL parts will be skipped"
	# the rl extra only on top of that torch (never let stable-baselines3 pull a CUDA build)
	if $(PY) -c "import torch" 2>/dev/null; then \
		$(PY) -m pip install --quiet -e '.[dev,rl,dask]'; \
	else \
		$(PY) -m pip install --quiet -e '.[dev,dask]'; \
	fi
	touch $(STAMP)

run: $(STAMP)
	$(VENV)/bin/uuv-tune --plan paper-staged --optimizer gp-bo --seed 0 --out runs/

test: $(STAMP)
	$(PY) -m pytest -q

bench: $(STAMP)
	$(PY) -m benchmarks.kernel_speed
	$(PY) -m benchmarks.gp_overhead
	$(PY) -m benchmarks.plan_time

lint: $(STAMP)
	$(VENV)/bin/ruff check .

clean:
	rm -rf $(VENV) runs .pytest_cache
