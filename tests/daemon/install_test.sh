#!/bin/sh
# SPDX-License-Identifier: MIT
# `cmake --install` puts the binaries, the unit with its sysusers/tmpfiles/udev
# files and the default configuration in place, and the installed daemon
# accepts the installed configuration. Usage: install_test.sh BUILD_DIR [EMULATOR...]
# (a cross build's installed rfcamd runs through its emulator, e.g. qemu-aarch64 -L SYSROOT)
set -eu
build=$1
shift
prefix=$(mktemp -d)
trap 'rm -rf "$prefix"' EXIT
cmake --install "$build" --prefix "$prefix" >/dev/null
for f in bin/rfcamd bin/rfcam lib/systemd/system/rfcamd.service lib/sysusers.d/rfcamd.conf \
         lib/tmpfiles.d/rfcamd.conf lib/udev/rules.d/99-rfcamd.rules etc/rfcam/rfcamd.toml etc/rfcam/rig-8.toml; do
  [ -s "$prefix/$f" ] || { echo "missing after install: $f"; exit 1; }
done
[ -x "$prefix/bin/rfcamd" ] || { echo "bin/rfcamd is not executable"; exit 1; }
grep -q '^ExecStart=.*/rfcamd --config ' "$prefix/lib/systemd/system/rfcamd.service" || { echo "unit lacks ExecStart"; exit 1; }
"$@" "$prefix/bin/rfcamd" --check --config "$prefix/etc/rfcam/rfcamd.toml"
echo "1 passed, 0 failed"
