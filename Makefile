# Two commands on a fresh machine: `make demo` and `make test`. Both set up .venv first.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
export MUJOCO_GL ?= egl

.PHONY: setup demo test bench bench-quick clean

setup: $(STAMP)

# Setup drops the new libraries' page cache (scripts/settle_page_cache.py: freshly written,
# they stay cached as large folios and every process counts whole folios as resident), then
# compiles the demo's numba kernels once, into numba's cache next to the sources: the first
# `cpsim run` then starts in about 2 s instead of waiting some 8 s on the compiler (the bench
# row "first run, cold numba cache" measures the wait without this).
$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test]'
	$(PY) scripts/settle_page_cache.py $(VENV)
	@echo "compiling the numba kernels once (about 10 s) ..."
	$(VENV)/bin/cpsim run hold --out $(VENV)/warmup-run > /dev/null
	rm -rf $(VENV)/warmup-run
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/cpsim run hold --video --out out/demo

# The layer contract first (import-linter, configured in pyproject.toml), then the tests;
# pytest exits 5 when it collects nothing: not a failure.
test: $(STAMP)
	$(VENV)/bin/lint-imports --no-cache
	$(PY) -m pytest -q -p no:cacheprovider tests; rc=$$?; [ $$rc -eq 5 ] && exit 0; exit $$rc

bench: $(STAMP)
	$(PY) -m pip install -q -e '.[test,bench]'
	$(PY) scripts/bench.py --out bench.json

bench-quick: $(STAMP)
	$(PY) scripts/bench.py --quick --out out/bench-quick.json

clean:
	rm -rf out build *.egg-info
