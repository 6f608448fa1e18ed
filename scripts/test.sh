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
# Browser tests drive Debian's Chromium through Playwright (never Playwright's own browser download).
if [[ ! -x /usr/bin/chromium ]]; then
  echo "== installing Debian's chromium for the browser tests"
  sudo_cmd=""
  [[ $(id -u) -ne 0 ]] && sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq chromium chromium-driver >/dev/null
fi
echo "== ruff"
"$venv/bin/ruff" check .
"$venv/bin/ruff" format --check .
echo "== mypy"
"$venv/bin/mypy"
echo "== pytest"
"$venv/bin/pytest" -q "$@"
