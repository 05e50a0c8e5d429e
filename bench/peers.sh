#!/usr/bin/env bash
# Side-by-side timing of illume's rasterizer against Mesa's llvmpipe (fixed-function
# OpenGL through OSMesa, ../shared/peers/mesa) on the same mesh, camera, lights and
# material, in the same run. Prints both frame times, their ratio, peak memory, and the
# PSNR between the two images.
#
#   bench/peers.sh                       # the Stanford dragon (871k triangles), 1920x1080
#   MESH=path/to/model.ply FRAMES=9 bench/peers.sh
#   ILLUME=/tmp/illume-old SHADING=phong bench/peers.sh   # another build; Phong for illume
#
# Needs ../shared (the peers and models) and Debian packages (the Mesa INSTALL.sh installs
# them with apt-get). Work files go to target/peers/.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
SHARED=${SHARED:-$ROOT/../shared}
MESH=${MESH:-$SHARED/data/models/stanford-dragon/dragon_vrip.ply}
FRAMES=${FRAMES:-15}
ILLUME=${ILLUME:-./target/dist/illume}
SHADING=${SHADING:-gouraud}
WORK=$ROOT/target/peers
[ -d "$SHARED/peers" ] || { echo "bench/peers.sh: $SHARED/peers is missing" >&2; exit 1; }

mkdir -p "$WORK"
if [ ! -x "$WORK/mesa/glref" ]; then
  rm -rf "$WORK/mesa" "$WORK/povray"
  cp -r "$SHARED/peers/mesa" "$SHARED/peers/povray" "$WORK/"
  chmod -R u+w "$WORK"
  (cd "$WORK/mesa" && ./INSTALL.sh --no-meshes)
fi
cargo build --profile dist --quiet

# One OBJ for both renderers: centred, bounding radius 0.95, with area-weighted normals.
name=$(basename "${MESH%.*}")
OBJ=$WORK/$name.obj
[ -s "$OBJ" ] || python3 "$WORK/povray/ply2obj.py" "$MESH" "$OBJ"

cat > "$WORK/$name.glref.txt" <<GL
mesh = $OBJ
width = 1920
height = 1080
eye = 0 1.2 3
target = 0 -0.08 0
up = 0 1 0
fov = 30
near = 0.5
far = 20
background = 0.1 0.1 0.12
ambient = 0.2 0.2 0.2
light0_position = 3.0 4.0 3.0
light0_color = 1.0 0.95 0.9
light0_attenuation = 1.0 0.05 0.01
light1_position = -4.0 -1.0 2.0
light1_color = 0.3 0.4 0.8
light1_attenuation = 1.0 0.1 0.0
mat_ambient = 0.7 0.3 0.2
mat_diffuse = 0.7 0.3 0.2
mat_specular = 0.5 0.5 0.5
mat_shininess = 32
shading = smooth
cull = 1
GL

cat > "$WORK/$name.toml" <<TOML
# The same scene as $name.glref.txt, in illume's terms.
[image]
width = 1920
height = 1080
background = [0.1, 0.1, 0.12]
[camera]
eye = [0.0, 1.2, 3.0]
target = [0.0, -0.08, 0.0]
fov = 30.0
near = 0.5
far = 20.0
[render]
backend = "raster"
shading = "$SHADING"
specular = "blinn"
cull_backfaces = true
[ambient]
intensity = [0.2, 0.2, 0.2]
[[lights]]
position = [3.0, 4.0, 3.0]
intensity = [1.0, 0.95, 0.9]
attenuation = { c1 = 1.0, c2 = 0.05, c3 = 0.01 }
[[lights]]
position = [-4.0, -1.0, 2.0]
intensity = [0.3, 0.4, 0.8]
attenuation = { c1 = 1.0, c2 = 0.1, c3 = 0.0 }
[materials.m]
color = [0.7, 0.3, 0.2]
ka = 1.0
kd = 1.0
ks = 0.5
shininess = 32.0
[[objects]]
mesh = "$OBJ"
material = "m"
TOML

field() { tr ' ' '\n' | awk -F= -v k="$1" '$1 == k { print $2 }'; }

run_pair() { # label rayon_threads lp_threads
  local label=$1 rt=$2 lp=$3
  local gl il
  gl=$(cd "$WORK/mesa" && env ${lp:+LP_NUM_THREADS=$lp} MESA_SHADER_CACHE_DISABLE=true ./glref "$WORK/$name.glref.txt" frames="$FRAMES" output="$WORK/$name.glref.png" 2>/dev/null)
  il=$(env ${rt:+RAYON_NUM_THREADS=$rt} "$ILLUME" render "$WORK/$name.toml" -q --stats --repeat "$FRAMES" -o "$WORK/$name.illume.png")
  local gl_ms gl_rss il_ms il_rss
  gl_ms=$(echo "$gl" | field ms_per_frame)
  gl_rss=$(echo "$gl" | field peak_rss_mb)
  il_ms=$(echo "$il" | awk '/renders/ { for (i = 1; i <= NF; i++) if ($i == "median") print $(i+1) }')
  [ -n "$il_ms" ] || il_ms=$(echo "$il" | awk '/^  render/ { print $2 }')
  il_rss=$(echo "$il" | awk '/peak mem/ { print $3 }')
  printf '%-28s llvmpipe %8.1f ms  illume %8.1f ms  ratio illume/llvmpipe %.2f  peak RSS MiB llvmpipe %s illume %s\n' \
    "$label" "$gl_ms" "$il_ms" "$(echo "$il_ms / $gl_ms" | bc -l)" "$gl_rss" "$il_rss"
}

echo "mesh: $MESH ($(grep -c '^f ' "$OBJ") triangles), 1920x1080, llvmpipe Gouraud, illume $SHADING ($ILLUME), 2 attenuated lights, median of $FRAMES frames"
run_pair "all cores" "" ""
run_pair "one core (LP_NUM_THREADS=0)" 1 0
python3 "$WORK/mesa/imgdiff.py" "$WORK/$name.illume.png" "$WORK/$name.glref.png" --tol 1 | sed 's/^/image diff illume vs llvmpipe: /'
