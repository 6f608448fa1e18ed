#!/usr/bin/env bash
# Install cadpath into a virtual environment (.venv, or $CADPATH_VENV) and open the studio on the
# bundled demo project at http://127.0.0.1:8080 (extra arguments go to `cadpath studio`).
set -euo pipefail
# the folder it was started from: a copy of the demo is saved there (outside the checkout)
export CADPATH_WORK_DIR="${CADPATH_WORK_DIR:-$PWD}"
cd "$(dirname "$0")/.."
venv="${CADPATH_VENV:-.venv}"
python="${PYTHON:-python3}"
if [[ ! -x "$venv/bin/python" ]]; then
  echo "== making the virtual environment $venv"
  "$python" -m venv "$venv"
fi
if ! "$venv/bin/python" -c "import cadpath.studio.studio" 2>/dev/null; then
  echo "== installing cadpath and its dependencies into $venv (the first time takes a few minutes: Pinocchio, OpenCascade, viser)"
  "$venv/bin/python" -m pip install --disable-pip-version-check --progress-bar on -e . 2>&1 \
    | grep --line-buffered -E "^(Collecting|Downloading|Installing|Successfully|ERROR|error)" || true
  "$venv/bin/python" -c "import cadpath.studio.studio" || { echo "the install failed; see the pip output above" >&2; exit 1; }
else
  "$venv/bin/python" -m pip install --quiet --disable-pip-version-check -e .
fi
echo "== starting the studio"
exec "$venv/bin/cadpath" studio "$@"
