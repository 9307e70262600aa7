# `pre-commit install` once, then every commit runs these on the files it changes.
# Local hooks: they use the venv's locked tools (`make setup`), so no hook version can
# drift from what CI runs (`make lint`, `make typecheck`, tests/test_lint.py).
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check (ruff.toml)
        entry: .venv/bin/ruff check --force-exclude
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format (ruff.toml)
        entry: .venv/bin/ruff format --force-exclude
        language: system
        types: [python]
      - id: mypy
        name: mypy (pyproject.toml [tool.mypy])
        entry: make typecheck
        language: system
        types: [python]
        pass_filenames: false
      - id: lock
        name: the venv matches requirements.lock
        entry: .venv/bin/python -m fireflyp.lock check requirements.lock
        language: system
        pass_filenames: false
        files: ^(requirements\.lock|setup\.cfg)$
