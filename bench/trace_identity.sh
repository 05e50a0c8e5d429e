#!/usr/bin/env bash
# Renders every scene in scenes/ (and scenes/gallery/) with the ray tracer, phong and flat,
# 1 and 4 samples, culling on and off, shadows on and off, to PFM, plus the torus and the
# 5x5 sphere grid of bench/trace_peers.sh (when target/peers/ has them) at 480x270.
# Compare two builds' directories byte for byte:
#
#   bench/trace_identity.sh OLD_BINARY /tmp/old
#   bench/trace_identity.sh target/dist/illume /tmp/new
#   diff -r /tmp/old /tmp/new && echo identical
set -euo pipefail
BIN=$(realpath "$1"); OUT=$2
cd "$(dirname "$0")/.."
mkdir -p "$OUT"
for s in scenes/*.toml scenes/gallery/*.toml; do
  n=$(basename "$(dirname "$s")")-$(basename "$s" .toml)
  for sh in flat phong; do
    for spp in 1 4; do
      for cull in cull no-cull; do
        for shadows in shadows no-shadows; do
          "$BIN" render "$s" --backend trace --shading $sh --samples $spp --$cull --$shadows \
            --width 160 --height 120 -q -o "$OUT/$n-$sh-$spp-$cull-$shadows.pfm" 2>/dev/null \
            || echo "failed: $s $sh $spp $cull $shadows"
        done
      done
    done
  done
done
for s in torus grid; do
  if [ -s target/peers/$s.toml ]; then
    for shadows in shadows no-shadows; do
      "$BIN" render target/peers/$s.toml --$shadows --width 480 --height 270 -q -o "$OUT/$s-$shadows.pfm"
    done
  fi
done
if [ -s target/peers/torus_primary.toml ]; then
  "$BIN" render target/peers/torus_primary.toml --width 480 --height 270 -q -o "$OUT/torus-primary.pfm"
fi
