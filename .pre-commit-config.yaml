# pre-commit hooks: the linters of `make lint`, run with the tools of your environment
# (activate .venv, with ruff from the dev extra, and a Rust toolchain on PATH).
#   pip install pre-commit && pre-commit install      # then they run on every `git commit`
#   pre-commit run --all-files                       # or all at once
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: ruff check --force-exclude
        language: system
        types_or: [python, pyi]
      - id: ruff-format
        name: ruff format
        entry: ruff format --force-exclude
        language: system
        types_or: [python, pyi]
      - id: cargo-fmt
        name: cargo fmt
        entry: cargo fmt --all
        language: system
        types: [rust]
        pass_filenames: false
      - id: cargo-clippy
        name: cargo clippy
        entry: cargo clippy --all-targets -- -D warnings
        language: system
        types: [rust]
        pass_filenames: false
      - id: cargo-clippy-python
        name: cargo clippy (python feature)
        entry: cargo clippy --lib --features python -- -D warnings
        language: system
        types: [rust]
        pass_filenames: false
