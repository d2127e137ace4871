#!/usr/bin/env bash
# Sets everything up and runs the system on its embedded defaults.
set -euo pipefail
cd "$(dirname "$0")"
bash setup.sh
. .venv/bin/activate
exo model info
exo model urdf --out out/recupera_reha.urdf
