#!/usr/bin/env bash
# Sets everything up and runs the whole system on its embedded defaults: migrates the
# database in ./data, starts the API server and a worker, and prints the URL and the first
# login. Arguments go to `exo up` (e.g. --port 8080). Stop with Ctrl-C.
set -euo pipefail
cd "$(dirname "$0")"
bash setup.sh
. .venv/bin/activate
exec exo up "$@"
