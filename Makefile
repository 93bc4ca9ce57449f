# cablers — developer tasks. `make help` lists them.
VENV ?= .venv
PY := $(VENV)/bin/python
PIP := $(PY) -m pip

.PHONY: help
help:  ## List the targets
	@grep -E '^[a-z-]+:.*##' $(MAKEFILE_LIST) | sed 's/:.*## /\t/'

$(PY):
	python3 -m venv $(VENV)
	$(PIP) install -q --upgrade pip

.PHONY: install
install: $(PY)  ## Build the release wheel and install it with the test tools into .venv
	rm -f python/cablers/*.so
	$(PIP) install -q '.[test,dev]'

.PHONY: test
test: install  ## The whole test suite: Rust core tests, then pytest on the installed package
	cargo test --release
	$(PY) -m pytest -q

.PHONY: lint
lint: $(PY)  ## cargo fmt/clippy, ruff, mypy and stubtest
	cargo fmt --all -- --check
	cargo clippy --all-targets -- -D warnings
	cargo clippy --lib --features python -- -D warnings
	$(VENV)/bin/ruff check python tests benches examples
	$(VENV)/bin/ruff format --check python tests benches examples
	$(VENV)/bin/mypy python/cablers
	cd /tmp && $(CURDIR)/$(PY) -m mypy.stubtest cablers._core

.PHONY: bench
bench: install  ## Criterion benches of the Rust core, then the SciPy comparison
	cargo bench --bench core
	$(PY) benches/compare_scipy.py

.PHONY: paper
paper: install  ## Reproduce the paper's figures into ./cablers-paper
	$(VENV)/bin/cablers paper
