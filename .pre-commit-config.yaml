# The checks .ci/run makes before the tests, run on every commit from the dev environment of
# the README (`python3 -m venv .venv && .venv/bin/pip install -e '.[dev]'`), so the versions
# are the project's own: `.venv/bin/pre-commit install` once, then commit as usual.
minimum_pre_commit_version: "4.4.0"  # `language: unsupported` (formerly `system`)
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: .venv/bin/ruff check src tests benchmarks
        language: unsupported
        pass_filenames: false
        types_or: [python, pyi, toml]
      - id: ruff-format
        name: ruff format --check
        entry: .venv/bin/ruff format --check src tests benchmarks
        language: unsupported
        pass_filenames: false
        types_or: [python, pyi]
      - id: mypy
        name: mypy (src and tests)
        entry: .venv/bin/mypy
        language: unsupported
        pass_filenames: false
        types_or: [python, pyi, toml]
      - id: radon
        name: no block ranked E or F (radon)
        entry: .ci/no-god-functions
        language: unsupported
        pass_filenames: false
        types: [python]
