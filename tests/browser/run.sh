#!/bin/sh
# SPDX-License-Identifier: MIT
# The live view in a real browser (docs/http.md): rfcamd on the virtual rig,
# Debian's chromium headless driven by playwright-core.
# Usage: run.sh RFCAMD SOURCE_DIR OUT_DIR      exit 77 (skipped) without chromium or node
set -eu
rfcamd=$1 src=$2 out=$3
chromium=$(command -v chromium || command -v chromium-browser || true)
if [ -z "$chromium" ]; then echo "skipped: no chromium (apt-get install chromium; scripts/install-deps does)"; exit 77; fi
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then
  echo "skipped: no node/npm (apt-get install nodejs npm; scripts/install-deps does)"; exit 77
fi
if ! /usr/bin/python3 -c 'import prometheus_client' 2>/dev/null; then
  echo "skipped: no python3-prometheus-client (scripts/install-deps installs it)"; exit 77
fi
modules=$(sh "$src/tests/browser/setup-node.sh")
mkdir -p "$out"
exec node "$src/tests/browser/live_view_test.mjs" --rfcamd "$rfcamd" --chromium "$chromium" --modules "$modules" \
  --source "$src" --out "$out"
