#!/usr/bin/env bash
# Sets everything up and runs the whole test suite (lint included). Arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")"
EXTRAS=test bash setup.sh
. .venv/bin/activate
ruff check .
ruff format --check .
python -m pytest "$@"
