#!/usr/bin/env bash
# Throughput of `illume batch` against a shell loop of `illume render`, on the
# same machine in the same run: N small thumbnails (default 1,000, 64 × 64)
# of the repository's meshes (the teapot, the Cornell box, a sphere, a cube),
# each a mesh rendered on its own with the automatic camera. Prints the
# renders per second of both, their ratio, and checks that both ways wrote
# byte-identical images.
#
#   bench/batch.sh                 # 1,000 thumbnails
#   N=200 SIZE=128 bench/batch.sh
#
# Work files go to target/bench-batch/.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
N=${N:-1000}
SIZE=${SIZE:-64}
WORK=$ROOT/target/bench-batch
BIN=$ROOT/target/dist/illume
cargo build --profile dist --quiet

rm -rf "$WORK"
mkdir -p "$WORK/batch" "$WORK/loop"
meshes=(
  "$ROOT/assets/teapot.obj"
  "$ROOT/scenes/models/cornell-box/CornellBox-Original.obj"
  "$ROOT/scenes/models/coarse_sphere.obj"
  "$ROOT/scenes/models/cube.obj"
)
for ((k = 0; k < N; k++)); do
  printf '{"mesh": "%s", "width": %d, "height": %d}\n' "${meshes[k % ${#meshes[@]}]}" "$SIZE" "$SIZE"
done >"$WORK/jobs.jsonl"

now() { date +%s.%N; }

t0=$(now)
"$BIN" batch "$WORK/jobs.jsonl" --out "$WORK/batch" --quiet
t1=$(now)
for ((k = 0; k < N; k++)); do
  "$BIN" render "${meshes[k % ${#meshes[@]}]}" --width "$SIZE" --height "$SIZE" -q -o "$WORK/loop/$k.png"
done
t2=$(now)

different=0
for ((k = 0; k < N; k++)); do
  cmp -s "$WORK/batch/$k.png" "$WORK/loop/$k.png" || different=$((different + 1))
done

awk -v n="$N" -v size="$SIZE" -v t0="$t0" -v t1="$t1" -v t2="$t2" -v diff="$different" \
    -v cpus="$(nproc)" -v cpu="$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//')" 'BEGIN {
  b = t1 - t0; l = t2 - t1
  printf "illume batch vs a shell loop of illume render: %d thumbnails of %dx%d\n", n, size, size
  printf "machine: %d vCPU, %s\n", cpus, cpu
  printf "  illume batch   %8.2f s  %8.1f renders/s\n", b, n / b
  printf "  shell loop     %8.2f s  %8.1f renders/s\n", l, n / l
  printf "  ratio          %8.1f x  (batch / loop, renders per second)\n", l / b
  printf "  images that differ between the two: %d of %d\n", diff, n
}'
[ "$different" = 0 ]
