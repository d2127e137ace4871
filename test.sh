#!/usr/bin/env bash
# Sets everything up and runs the whole test suite (lint included). Arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")"
EXTRAS=test bash setup.sh
. .venv/bin/activate
# The browser tests (tests/console) drive Debian's chromium; Playwright's own download is
# never used (no network but the package registries).
if [ ! -x /usr/bin/chromium ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "test.sh: installing Debian's chromium for the browser tests"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
  else
    echo "test.sh: the browser tests need Debian's chromium: sudo apt-get install -y chromium" >&2
    exit 1
  fi
fi
# The report tests (tests/reports) read the PDFs with poppler's pdftotext and pdftoppm.
if ! command -v pdftotext >/dev/null 2>&1 || ! command -v pdftoppm >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    echo "test.sh: installing poppler-utils (pdftotext, pdftoppm) for the report tests"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq poppler-utils >/dev/null
  else
    echo "test.sh: the report tests need pdftotext and pdftoppm: sudo apt-get install -y poppler-utils" >&2
    exit 1
  fi
fi
ruff check .
ruff format --check .
# Two worker processes (a 2-core machine: most tests wait on servers, solvers or the simulated
# robot); tests/conftest.py keeps each module's (and each shared folder's) tests on one worker.
# EXO_TEST_WORKERS=0 runs everything in this process.
python -m pytest -n "${EXO_TEST_WORKERS:-2}" "$@"
