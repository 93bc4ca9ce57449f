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

.PHONY: build-dev
build-dev: $(PY)  ## Debug build (maturin develop) installed in editable mode with the test and dev tools
	$(PIP) install -q 'maturin>=1.9.4,<2'
	VIRTUAL_ENV=$(abspath $(VENV)) $(VENV)/bin/maturin develop --profile dev --extras test,dev

.PHONY: test-fast
test-fast: $(PY)  ## pytest without the tests marked slow, on what is installed in .venv (after build-dev)
	$(PY) -m pytest -q -m "not slow"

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

.PHONY: docs
docs: $(PY)  ## Build the documentation site into site/ (mkdocs --strict); needs cablers in .venv
	$(PY) -c 'import tomllib; print("\n".join(tomllib.load(open("pyproject.toml", "rb"))["project"]["optional-dependencies"]["docs"]))' > $(VENV)/docs-requirements.txt
	$(PIP) install -q -r $(VENV)/docs-requirements.txt
	$(PY) docs/generate.py
	NO_MKDOCS_2_WARNING=1 $(PY) -m mkdocs build --strict
