#!/usr/bin/env bash
# Install what the tests need into a virtual environment (.venv, or $CADPATH_VENV) and run them all:
# ruff (lint + format check), mypy, then pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${CADPATH_VENV:-.venv}"
python="${PYTHON:-python3}"
if [[ ! -x "$venv/bin/python" ]]; then
  "$python" -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -e ".[test]"
echo "== ruff"
"$venv/bin/ruff" check .
"$venv/bin/ruff" format --check .
echo "== mypy"
"$venv/bin/mypy"
echo "== pytest"
"$venv/bin/pytest" -q "$@"
