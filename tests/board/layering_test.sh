#!/bin/sh
# SPDX-License-Identifier: MIT
# Layering: pipeline < drivers < appliance. Every quoted #include in a layer's
# sources must resolve inside that layer or a layer below it, and every
# rfcam_* target a layer's CMakeLists links must belong to that layer or below.
set -eu
root=${1:?usage: layering_test.sh SOURCE_DIR}
cd "$root"
fail=0
check() { # layer, allowed folders...
  layer=$1; shift
  for f in $(find "$layer" -name '*.cpp' -o -name '*.hpp' -o -name '*.h' -o -name '*.c' | sort); do
    for inc in $(sed -n 's/^[[:space:]]*#[[:space:]]*include[[:space:]]*"\([^"]*\)".*/\1/p' "$f"); do
      found=
      [ -e "$(dirname "$f")/$inc" ] && found=1
      if [ -z "$found" ]; then
        for d in "$@"; do
          if [ -n "$(find "$d" -path "*/$inc" -print -quit 2>/dev/null)" ]; then found=1; break; fi
        done
      fi
      if [ -z "$found" ]; then
        echo "layering: $f includes \"$inc\", which is not in $* (a folder above $layer?)"
        fail=1
      fi
    done
  done
}
check pipeline pipeline
check drivers pipeline drivers
check mcu mcu
# Target names: drivers link no rfcam_appliance_* target, pipeline links only rfcam_pipeline*.
if grep -n 'rfcam_appliance_\|rfcamd' drivers/*/CMakeLists.txt drivers/CMakeLists.txt; then
  echo "layering: a drivers/ target links an appliance target"; fail=1
fi
if grep -n 'rfcam_drivers_\|rfcam_appliance_' pipeline/CMakeLists.txt; then
  echo "layering: pipeline/ links a target above it"; fail=1
fi
[ $fail -eq 0 ] && echo "layering ok: pipeline < drivers < appliance"
exit $fail
