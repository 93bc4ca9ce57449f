# cablers — developer tasks. `make help` lists them.
VENV ?= .venv
PY := $(VENV)/bin/python
WHEEL_VENV ?= /tmp/cablers-wheel-venv
PIP := $(PY) -m pip

.PHONY: help
help:  ## List the targets
	@grep -E '^[a-z-]+:.*##' $(MAKEFILE_LIST) | sed 's/:.*## /\t/'

$(PY):
	python3 -m venv $(VENV)
	$(PIP) install -q --upgrade pip

# What the release wheel is built from: `make install` (and so `make test`) builds the abi3
# wheel into dist/ once and installs that file into .venv; `make wheel-test` installs the same
# file into a fresh venv. Both are redone only when one of these is newer than their stamps
# (a second `make test` skips the build and the install).
WHEEL_SOURCES := Cargo.toml Cargo.lock pyproject.toml \
	$(shell find rust/src python/cablers -type f -not -name '*.so' -not -name '*.pyc')
WHEEL_STAMP := dist/.cablers-wheel-built
INSTALL_STAMP := $(VENV)/.cablers-release-installed
# Test processes: one per core (pytest-xdist); PYTEST_WORKERS=0 runs the suite in one process.
PYTEST_WORKERS ?= auto

$(WHEEL_STAMP): $(WHEEL_SOURCES) | $(PY)
	rm -rf dist python/cablers/*.so
	$(PIP) install -q 'maturin>=1.9.4,<2'
	$(VENV)/bin/maturin build --release -o dist
	touch $@

$(INSTALL_STAMP): $(WHEEL_STAMP)
	$(PIP) install -q "$$(ls dist/cablers-*.whl)[test,dev]"
	$(PIP) install -q --force-reinstall --no-deps "$$(ls dist/cablers-*.whl)"
	touch $@

.PHONY: install
install: $(INSTALL_STAMP)  ## Build the release wheel and install it with the test tools into .venv (skipped when nothing it is built from changed; delete $(INSTALL_STAMP) to force it)

.PHONY: build-dev
build-dev: $(PY)  ## Debug build (maturin develop) installed in editable mode with the test and dev tools
	rm -f $(INSTALL_STAMP)
	$(PIP) install -q 'maturin>=1.9.4,<2'
	VIRTUAL_ENV=$(abspath $(VENV)) $(VENV)/bin/maturin develop --profile dev --extras test,dev

.PHONY: test-fast
test-fast: $(PY)  ## pytest without the tests marked slow, on what is installed in .venv (after build-dev)
	$(PY) -m pytest -q -m "not slow" -n $(PYTEST_WORKERS)

.PHONY: test
test: install  ## The whole test suite: Rust core tests, then pytest on the installed package
	cargo test --release
	$(PY) -m pytest -q -n $(PYTEST_WORKERS)

.PHONY: wheel-test
wheel-test: $(WHEEL_STAMP)  ## Install the release abi3 wheel (built once, as for `make install`) in a fresh venv with no Rust on PATH, run `cablers paper` and the fast suite against it
	rm -rf $(WHEEL_VENV)
	python3 -m venv $(WHEEL_VENV)
	$(WHEEL_VENV)/bin/pip install -q --upgrade pip
	$(WHEEL_VENV)/bin/pip install -q "$$(ls dist/cablers-*.whl)[test,dataframe,design,xarray]"
	out=$$(mktemp -d) && cd "$$out" && env -i HOME="$$HOME" PATH=/usr/bin:/bin $(abspath $(WHEEL_VENV))/bin/cablers paper --out "$$out/paper" --quiet && ls "$$out/paper" >/dev/null && rm -rf "$$out"
	env -i HOME="$$HOME" PATH=/usr/bin:/bin $(abspath $(WHEEL_VENV))/bin/python -m pytest -q -m "not slow" -p no:cacheprovider -n $(PYTEST_WORKERS)

.PHONY: lint
lint: $(PY)  ## cargo fmt/clippy/doc, ruff, mypy (package and tests) and stubtest
	cargo fmt --all -- --check
	cargo clippy --all-targets -- -D warnings
	cargo clippy --lib --features python -- -D warnings
	RUSTDOCFLAGS="-D warnings" cargo doc --no-deps
	$(VENV)/bin/ruff check python tests benches examples
	$(VENV)/bin/ruff format --check python tests benches examples
	$(VENV)/bin/mypy python/cablers tests
	cd /tmp && $(CURDIR)/$(PY) -m mypy.stubtest cablers._core

.PHONY: bench
bench: install  ## Criterion benches of the Rust core, then the SciPy comparison
	cargo bench --bench core
	$(PY) benches/compare_scipy.py

.PHONY: bench-peers
bench-peers: install  ## Peer baselines (numba port, numbalsoda, JAX + diffrax, numba Monte Carlo) against cablers: benches/peers/RESULTS.md and docs/generated/peers_work_precision.png (numbalsoda needs gfortran)
	$(PY) -c 'import tomllib; print("\n".join(tomllib.load(open("pyproject.toml", "rb"))["project"]["optional-dependencies"]["bench"]))' > $(VENV)/bench-requirements.txt
	$(PIP) install -q -r $(VENV)/bench-requirements.txt
	$(PY) benches/peers/run.py $(PEERS_ARGS)

.PHONY: paper
paper: install  ## Reproduce the paper's figures into ./cablers-paper
	$(VENV)/bin/cablers paper

.PHONY: docs
docs: $(PY)  ## Build the documentation site into site/ (mkdocs --strict); needs cablers in .venv
	$(PY) -c 'import tomllib; print("\n".join(tomllib.load(open("pyproject.toml", "rb"))["project"]["optional-dependencies"]["docs"]))' > $(VENV)/docs-requirements.txt
	$(PIP) install -q -r $(VENV)/docs-requirements.txt
	$(PY) docs/generate.py
	NO_MKDOCS_2_WARNING=1 $(PY) -m mkdocs build --strict
