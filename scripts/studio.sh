#!/usr/bin/env bash
# Install cadpath into a virtual environment (.venv, or $CADPATH_VENV) and run the main job on the
# bundled demo.
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${CADPATH_VENV:-.venv}"
python="${PYTHON:-python3}"
if [[ ! -x "$venv/bin/python" ]]; then
  "$python" -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -e .
exec "$venv/bin/cadpath" demo "$@"
