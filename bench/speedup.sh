#!/usr/bin/env bash
# The two-core speed-up of each stage of illume's rasterizer frame (and of the ray
# tracer's build and trace) on the same scene: one thread against two, alternated,
# each the median render of --repeat frames, the median over ROUNDS alternations.
#
#   bench/speedup.sh                 # the dragon of bench/peers.sh, 1920x1080, Gouraud
#   SCENE=path/to/scene.toml ROUNDS=7 bench/speedup.sh
#
# Needs the dragon scene bench/peers.sh writes (target/peers/dragon_vrip.toml) unless
# SCENE is given.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
SCENE=${SCENE:-$ROOT/target/peers/dragon_vrip.toml}
ROUNDS=${ROUNDS:-5}
FRAMES=${FRAMES:-15}
ILLUME=${ILLUME:-$ROOT/target/dist/illume}
[ -s "$SCENE" ] || { echo "bench/speedup.sh: $SCENE is missing (bench/peers.sh writes it)" >&2; exit 1; }
[ -x "$ILLUME" ] || cargo build --profile dist --quiet -p illume
[ "$(nproc)" -ge 2 ] || { echo "bench/speedup.sh: needs two cores" >&2; exit 1; }
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT

# One render's times as "stage|ms" lines: the frame, each stage --stats lists, and for the
# ray tracer its build and the trace after it.
stages() { # threads
  RAYON_NUM_THREADS=$1 "$ILLUME" render "$SCENE" -q --stats --repeat "$FRAMES" -o "$TMP/out.png" |
    awk '
      function name(from,   s, i) { s = $from; for (i = from + 1; i <= NF; i++) s = s " " $i; sub(/:.*/, "", s); return s }
      /^  renders/ { for (i = 1; i <= NF; i++) if ($i == "median") print "frame|" $(i + 1) }
      /^  stages/ { block = 1; print name(4) "|" $2; next }
      block && /^    / && $2 == "ms" { print name(3) "|" $1; next }
      { block = 0 }
      /^  build / { print "BVH build|" $2 }
      /^  trace / { print "trace after the build|" $2 }'
}

for r in $(seq "$ROUNDS"); do
  for t in 1 2; do stages "$t" | sed "s/^/$t|/" >> "$TMP/all.txt"; done
done

echo "scene: $SCENE, median of $ROUNDS alternations of one and two threads, each the median of $FRAMES frames"
printf '%-34s %10s %10s %9s\n' stage "1 thread" "2 threads" speed-up
awk -F'|' '
  { key = $2; v[key, $1] = v[key, $1] " " $3; if (!(key in seen)) { seen[key] = 1; order[++n] = key } }
  function median(s,   a, k, i, j, t) {
    k = split(s, a, " ")
    for (i = 1; i <= k; i++) for (j = i + 1; j <= k; j++) if (a[j] + 0 < a[i] + 0) { t = a[i]; a[i] = a[j]; a[j] = t }
    return a[int((k + 1) / 2)]
  }
  END {
    for (i = 1; i <= n; i++) {
      one = median(v[order[i], 1]); two = median(v[order[i], 2])
      printf "%-34s %7.1f ms %7.1f ms %8.2fx\n", order[i], one, two, (two > 0 ? one / two : 0)
    }
  }' "$TMP/all.txt"
