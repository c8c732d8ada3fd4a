#!/bin/sh
# SPDX-License-Identifier: MIT
# The arm64 daemon end to end under qemu-aarch64: the board's rfcamd (this
# cross build) serves a replayed pair of frames rendered by the host's virtual
# rig; the host's `rfcam get` fetches its edge map over TCP, which must equal,
# pixel for pixel, the host daemon's for the same frames and the host's scalar
# reference extractor (the pipeline is exact on every instruction set), and
# INFO must say the NEON kernels ran.
# Usage: arm64_e2e_test.sh ARM64_RFCAMD HOST_BUILD_DIR SYSROOT SOURCE_DIR
set -eu
rfcamd_arm64=$1
host=$2
sysroot=$3
src=$4
rfcam="$host/appliance/rfcam"
rfcamd_host="$host/appliance/rfcamd/rfcamd"
command -v qemu-aarch64 >/dev/null || { echo "qemu-aarch64 is missing: apt-get install qemu-user (scripts/install-deps)"; exit 1; }
[ -x "$rfcam" ] && [ -x "$rfcamd_host" ] || { echo "no host build at $host: cmake --preset release && cmake --build --preset release"; exit 1; }
work=$(mktemp -d)
pids=""
cleanup() {
  for p in $pids; do kill "$p" 2>/dev/null || true; done
  for p in $pids; do wait "$p" 2>/dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT

# One pair from the host's virtual rig, replayed in a loop: every frame the
# daemons publish is this pair, whenever it is fetched.
"$rfcam" sim render --scene bin --seed 3 --size 320x240 --out "$work/scene" >/dev/null
mkdir -p "$work/replay"
cp "$work/scene/m1.png" "$work/replay/m1.png"
cp "$work/scene/m2.png" "$work/replay/m2.png"
cat >"$work/replay/manifest.toml" <<EOT
fps = 5.0
loop = true
[[frame]]
file = "m1.png"
slot = 0
[[frame]]
file = "m2.png"
slot = 1
EOT
cp "$src/config/rig-8.toml" "$work/rig-8.toml"
config() { # PORT
  cat <<EOT
[camera]
backend = "replay"
replay_dir = "replay"
width = 320
height = 240
fps = 5.0
[rig]
file = "rig-8.toml"
[led]
link = "replay"
[pipeline]
threads = 2
[server]
bind = "127.0.0.1"
port = $1
[log]
level = "warn"
EOT
}
port_arm=$((20000 + $$ % 20000))
port_host=$((port_arm + 1))
config "$port_arm" >"$work/arm64.toml"
config "$port_host" >"$work/host.toml"

qemu-aarch64 -L "$sysroot" "$rfcamd_arm64" --config "$work/arm64.toml" 2>"$work/arm64.log" &
pids="$pids $!"
"$rfcamd_host" --config "$work/host.toml" 2>"$work/host.log" &
pids="$pids $!"

get() { # PORT OUT: retries while the daemon starts (qemu: a few seconds)
  i=0
  while ! "$rfcam" get --port "$1" --timeout 20 --out "$2" >/dev/null 2>"$work/get.err"; do
    i=$((i + 1))
    if [ $i -ge 30 ]; then
      echo "rfcam get from port $1 failed: $(cat "$work/get.err")"
      echo "daemon log:"; cat "$work/arm64.log" "$work/host.log"
      exit 1
    fi
    sleep 1
  done
}
get "$port_arm" "$work/arm64_labels.png"
get "$port_host" "$work/host_labels.png"
"$rfcam" extract --method two-shot --rig "$work/rig-8.toml" --m1 "$work/replay/m1.png" --m2 "$work/replay/m2.png" \
  --out "$work/reference_labels.png"

# No edges at all (M1 as both frames) must differ: the maps compared are not empty.
"$rfcam" extract --method two-shot --rig "$work/rig-8.toml" --m1 "$work/replay/m1.png" --m2 "$work/replay/m1.png" \
  --out "$work/empty_labels.png"
if cmp -s "$work/reference_labels.png" "$work/empty_labels.png"; then
  echo "the reference label map has no edges: the comparison would prove nothing"
  exit 1
fi

info=$("$rfcam" info --port "$port_arm" 2>/dev/null || true)
case "$info" in
*'"extractor": "fast-neon"'*) ;;
*) echo "the arm64 daemon does not report the NEON kernels: $info"; exit 1 ;;
esac
cmp -s "$work/arm64_labels.png" "$work/host_labels.png" || { echo "arm64 and host label maps differ"; exit 1; }
cmp -s "$work/arm64_labels.png" "$work/reference_labels.png" || { echo "arm64 label map differs from the reference extractor's"; exit 1; }
echo "arm64 INFO: $info" | cut -c1-200
echo "1 passed, 0 failed (arm64 rfcamd under qemu-aarch64: labels equal to the host daemon's and the reference)"
