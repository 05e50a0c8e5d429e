#!/usr/bin/env bash
# Renders every scene in scenes/ (and scenes/gallery/) with the rasterizer at every
# shading, 1, 2, 4 and 9 samples, culling on and off, to PFM, plus the dragon of
# bench/peers.sh at 1920x1080 when target/peers/ has it. Compare two builds'
# directories byte for byte:
#
#   bench/raster_identity.sh OLD_BINARY /tmp/old
#   bench/raster_identity.sh target/dist/illume /tmp/new
#   diff -r /tmp/old /tmp/new && echo identical
set -euo pipefail
BIN=$(realpath "$1"); OUT=$2
cd "$(dirname "$0")/.."
mkdir -p "$OUT"
for s in scenes/*.toml scenes/gallery/*.toml; do
  n=$(basename "$(dirname "$s")")-$(basename "$s" .toml)
  for sh in flat gouraud phong; do
    for spp in 1 2 4 9; do
      for cull in cull no-cull; do
        "$BIN" render "$s" --backend raster --shading $sh --samples $spp --$cull \
          --width 240 --height 180 -q -o "$OUT/$n-$sh-$spp-$cull.pfm" 2>/dev/null \
          || echo "failed: $s $sh $spp $cull"
      done
    done
  done
done
if [ -s target/peers/dragon_vrip.toml ]; then
  for sh in flat gouraud phong; do
    "$BIN" render target/peers/dragon_vrip.toml --shading $sh -q -o "$OUT/dragon-$sh.pfm"
  done
  "$BIN" render target/peers/dragon_vrip.toml --samples 4 --no-cull -q -o "$OUT/dragon-gouraud-4-no-cull.pfm"
fi
