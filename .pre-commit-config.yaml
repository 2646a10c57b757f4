# pre-commit hooks: ruff lint (with fixes) and ruff format, configured by pyproject.toml.
# Set up once with `pip install pre-commit && pre-commit install`; run on everything
# with `pre-commit run --all-files`. The hooks install their own pinned ruff from PyPI.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: ruff check --fix --force-exclude
        language: python
        additional_dependencies: ["ruff==0.17.7"]
        types_or: [python, pyi]
        require_serial: true
      - id: ruff-format
        name: ruff format
        entry: ruff format --force-exclude
        language: python
        additional_dependencies: ["ruff==0.17.7"]
        types_or: [python, pyi]
        require_serial: true
