# The checks CI runs before the tests, as local hooks (they use the tools of the active environment:
# pip install -e ".[train,test]" pre-commit && pre-commit install).
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check
        entry: python -m ruff check
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format --check
        entry: python -m ruff format --check
        language: system
        types: [python]
      - id: mypy
        name: mypy uav_mujoco
        entry: python -m mypy
        language: system
        pass_filenames: false
        files: ^uav_mujoco/
