# pre-commit install; then every commit is checked as CI checks it (tests/test_style.py)
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff (line length and lint rules from pyproject.toml)
        entry: ruff check
        language: system
        types: [python]
      - id: architecture
        name: the package's layers and import rules (tests/test_architecture.py)
        entry: python -m pytest -q -p no:xdist tests/test_architecture.py
        language: system
        pass_filenames: false
        files: ^warpdfc/
