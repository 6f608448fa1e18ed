#!/usr/bin/env bash
# Install cadpath into a virtual environment (.venv, or $CADPATH_VENV) and open the studio on the
# bundled demo project at http://127.0.0.1:8080 (extra arguments go to `cadpath studio`).
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${CADPATH_VENV:-.venv}"
python="${PYTHON:-python3}"
if [[ ! -x "$venv/bin/python" ]]; then
  "$python" -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -e .
exec "$venv/bin/cadpath" studio "$@"
