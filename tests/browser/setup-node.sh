#!/bin/sh
# SPDX-License-Identifier: MIT
# Installs the browser test's one npm package (playwright-core, which drives
# the system's chromium; it downloads no browser) into a cache outside the
# tree, once, and prints the node_modules folder.
#   RFCAM_CACHE_DIR (default ~/.cache/rfcam)/node/node_modules
set -eu
version=1.66.0
dir="${RFCAM_CACHE_DIR:-$HOME/.cache/rfcam}/node"
if [ ! -f "$dir/node_modules/playwright-core/package.json" ] ||
   ! grep -q "\"version\": \"$version\"" "$dir/node_modules/playwright-core/package.json"; then
  mkdir -p "$dir"
  npm install --silent --no-audit --no-fund --prefix "$dir" "playwright-core@$version" >&2
fi
echo "$dir/node_modules"
