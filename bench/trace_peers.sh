#!/usr/bin/env bash
# Side-by-side timing of illume's ray tracer against POV-Ray 3.7 (the 5x5 sphere grid and
# a 1M-triangle torus) and Embree 3 (primary-ray throughput and BVH build on the same
# torus), in the same run, at 1920x1080 on the peers' shared views (../shared/peers,
# README-povray-embree.md). Shadows are on for POV-Ray and illume: POV-Ray's shadowless
# lights drop the highlights, so "shadows off" would time less than the model asks for.
#
#   bench/trace_peers.sh            # TRIS=1000000 REPS=5 by default
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
SHARED=${SHARED:-$ROOT/../shared}
TRIS=${TRIS:-1000000}
REPS=${REPS:-5}
WORK=$ROOT/target/peers
[ -d "$SHARED/peers" ] || { echo "bench/trace_peers.sh: $SHARED/peers is missing" >&2; exit 1; }
mkdir -p "$WORK"
for p in povray embree; do
  if [ ! -d "$WORK/$p" ]; then cp -r "$SHARED/peers/$p" "$WORK/"; chmod -R u+w "$WORK/$p"; fi
done
command -v povray >/dev/null || (cd "$WORK/povray" && ./INSTALL.sh)
[ -x "$WORK/embree/rtcast" ] || (cd "$WORK/embree" && ./INSTALL.sh)
cargo build --profile dist --quiet
ILLUME=$ROOT/target/dist/illume
TORUS=$WORK/torus_$TRIS.obj
[ -s "$TORUS" ] || python3 "$WORK/povray/mkmesh.py" torus "$TRIS" "$TORUS"

# --- the 5x5 sphere grid -------------------------------------------------------------
python3 "$WORK/povray/topov.py" --scene spheres --out "$WORK/grid.pov" 2>/dev/null
{
  cat <<'TOML'
[image]
width = 1920
height = 1080
[camera]
eye = [0.0, 0.0, 8.0]
target = [0.0, 0.0, 0.0]
fov = 36.0
[render]
backend = "trace"
shadows = true
[ambient]
intensity = 1.0
[[lights]]
position = [-4.0, 4.0, 10.0]
TOML
  for j in 0 1 2 3 4; do for i in 0 1 2 3 4; do
    ka=$(echo "($i + 5 * $j) / 24" | bc -l)
    printf '[materials.m%d%d]\ncolor = [1.0, 0.0, 0.0]\nka = %.6f\nkd = 0.6\nks = 0.9\nshininess = 20.0\n' "$i" "$j" "$ka"
    printf '[[objects]]\nsphere = { center = [%d.0, %d.0, 0.0], radius = 0.42 }\nmaterial = "m%d%d"\n' $((i - 2)) $((j - 2)) "$i" "$j"
  done; done
} > "$WORK/grid.toml"

# --- the torus ---------------------------------------------------------------------------
python3 "$WORK/povray/topov.py" --scene mesh --obj "$TORUS" --out "$WORK/torus.pov" 2>/dev/null
cat > "$WORK/torus.toml" <<TOML
[image]
width = 1920
height = 1080
[camera]
eye = [0.0, 1.2, 3.0]
target = [0.0, -0.08, 0.0]
fov = 30.0
[render]
backend = "trace"
shadows = true
[ambient]
intensity = 1.0
[[lights]]
position = [-2.5, 4.0, 3.0]
[materials.m]
color = [0.9, 0.55, 0.25]
ka = 0.1
kd = 0.7
ks = 0.5
shininess = 40.0
[[objects]]
mesh = "$TORUS"
material = "m"
TOML
# Primary rays only, Lambert only: the closest analogue of rtcast's shading.
sed -e 's/shadows = true/shadows = false\nterms = { specular = false }/' "$WORK/torus.toml" > "$WORK/torus_primary.toml"

median() { sort -g | awk '{ a[NR] = $1 } END { print a[int((NR + 1) / 2)] }'; }

pov_time() { # scene.pov -> "trace_s parse_s rss_mb wall_s"
  local traces="" parses="" walls="" rss=0
  for _ in $(seq "$REPS"); do
    local err
    err=$( { /usr/bin/time -v povray +I"$1" +O"$WORK/pov.png" +W1920 +H1080 -A +WT2 -D File_Gamma=1.0 +GS -V >/dev/null; } 2>&1 )
    traces="$traces $(echo "$err" | grep -m1 'Trace Time' | grep -o '([0-9.]* seconds)' | tr -d '(a-z )')"
    parses="$parses $(echo "$err" | grep -m1 'Parse Time' | grep -o '([0-9.]* seconds)' | tr -d '(a-z )')"
    # "Elapsed (wall clock) time (h:mm:ss or m:ss): 0:05.92"
    walls="$walls $(echo "$err" | awk '/Elapsed \(wall clock\)/ { n = split($NF, t, ":"); s = 0; for (i = 1; i <= n; i++) s = s * 60 + t[i]; print s }')"
    rss=$(echo "$err" | awk -F: '/Maximum resident/ { print int($2 / 1024) }')
  done
  echo "$(echo $traces | tr ' ' '\n' | median) $(echo $parses | tr ' ' '\n' | median) $rss $(echo $walls | tr ' ' '\n' | median)"
}
illume_whole() { # scene.toml -> wall seconds of one whole process (load, build, render, PNG), median
  local walls=""
  for _ in $(seq "$REPS"); do
    /usr/bin/time -o "$WORK/time.txt" -f '%e' "$ILLUME" render "$1" -q -o "$WORK/illume.png"
    walls="$walls $(cat "$WORK/time.txt")"
  done
  echo $walls | tr ' ' '\n' | median
}

illume_time() { # scene.toml -> "render_ms build_ms mrays rss_mb"
  local out
  out=$("$ILLUME" render "$1" -q --stats --repeat "$REPS" -o "$WORK/illume.png")
  local render build mrays rss
  render=$(echo "$out" | awk '/renders/ { for (i = 1; i <= NF; i++) if ($i == "median") print $(i+1) }')
  build=$(echo "$out" | awk '/^  build/ { print $2 }')
  mrays=$(echo "$out" | awk '/Mrays\/s/ { print $1 }')
  rss=$(echo "$out" | awk '/peak mem/ { print $3 }')
  echo "$render $build $mrays $rss"
}

field() { tr ' ' '\n' | awk -F= -v k="$1" '$1 == k { print $2 }'; }

echo "== 5x5 sphere grid, 1920x1080, shadows on, 2 threads, median of $REPS"
read -r pt pp prss _ <<<"$(pov_time "$WORK/grid.pov")"
read -r it ib im irss <<<"$(illume_time "$WORK/grid.toml")"
printf 'POV-Ray trace %.3f s (parse %.3f s, %s MiB)   illume render %.1f ms (%s MiB)   ratio illume/POV-Ray %.3f\n' \
  "$pt" "$pp" "$prss" "$it" "$irss" "$(echo "$it / 1000 / $pt" | bc -l)"

echo "== torus, $(grep -c '^f ' "$TORUS") triangles, shadows on"
read -r pt pp prss pw <<<"$(pov_time "$WORK/torus.pov")"
read -r it ib im irss <<<"$(illume_time "$WORK/torus.toml")"
iw=$(illume_whole "$WORK/torus.toml")
printf 'POV-Ray parse+build %.2f s, trace %.3f s (%s MiB)   illume build %s ms, render %.1f ms incl. build (%s MiB, %s Mrays/s)   trace ratio illume/POV-Ray %.3f\n' \
  "$pp" "$pt" "$prss" "$ib" "$it" "$irss" "$im" "$(echo "($it - $ib) / 1000 / $pt" | bc -l)"
printf 'whole process, start to written PNG: POV-Ray %.2f s   illume %.2f s   ratio illume/POV-Ray %.3f\n' \
  "$pw" "$iw" "$(echo "$iw / $pw" | bc -l)"

echo "== torus, primary rays (Lambert shading), against Embree rtcast"
read -r it ib im irss <<<"$(illume_time "$WORK/torus_primary.toml")"
for mode in 1 16; do
  e=$("$WORK/embree/rtcast" --obj "$TORUS" --quality high --packet "$mode" --threads 2 --reps "$REPS" --build-reps 3 2>/dev/null)
  printf 'Embree packet %-2s build %s ms, %s Mrays/s (%s MiB)   illume build %s ms, %s Mrays/s (%s MiB)   throughput ratio illume/Embree %.3f, build ratio %.2f\n' \
    "$mode" "$(echo "$e" | field build_ms)" "$(echo "$e" | field mrays_per_s)" "$(echo "$e" | field maxrss_mb)" \
    "$ib" "$im" "$irss" "$(echo "$im / $(echo "$e" | field mrays_per_s)" | bc -l)" "$(echo "$ib / $(echo "$e" | field build_ms)" | bc -l)"
done
