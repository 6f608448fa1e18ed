#!/usr/bin/env bash
# Install what the tests need into a virtual environment (.venv, or $CADPATH_VENV) and run them all:
# ruff (lint + format check), mypy, then pytest on two workers.
#   FAST=1 bash scripts/test.sh   the fast loop: ruff, then every test but the browser and slow ones
#   bash scripts/test.sh -k timing  extra arguments go to pytest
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
workers="${PYTEST_WORKERS:-2}"
echo "== ruff"
"$venv/bin/ruff" check .
"$venv/bin/ruff" format --check .
if [[ "${FAST:-0}" == "1" ]]; then
  echo "== pytest (fast loop: not browser, not slow)"
  "$venv/bin/pytest" -q -n "$workers" -m "not browser and not slow" "$@"
  exit 0
fi
echo "== mypy"
"$venv/bin/mypy"
echo "== pytest"
"$venv/bin/pytest" -q -n "$workers" "$@"
