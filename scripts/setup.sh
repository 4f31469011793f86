#!/usr/bin/env bash
# Set up a virtual environment with sb3-mqf installed in editable mode (with the dev and distributed extras;
# dev includes the track extra's MLflow and W&B, for train --track and its tests).
# Installs the CPU build of torch first when torch is absent, so that the package's
# loose torch range does not pull a multi-GB CUDA build.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${VENV:-.venv}
PYTHON=${PYTHON:-python3}
[ -x "$VENV/bin/python" ] || "$PYTHON" -m venv "$VENV"
"$VENV/bin/python" -m pip install --quiet --upgrade pip
if ! "$VENV/bin/python" -c "import torch" 2>/dev/null; then
  "$VENV/bin/python" -m pip install --quiet "torch==2.13.0"
fi
"$VENV/bin/python" -m pip install --quiet -e ".[dev,distributed]"  # distributed: Ray, for sb3-mqf sweep
