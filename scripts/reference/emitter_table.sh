#!/bin/sh
# The light-field emitter against the 2016 study's Table 6.1: the red-ball
# light field captured by 1, 9 and 25 cameras (rig redball-grid), shown by
# the lightfield emitter (scene redball-lightfield) and rendered at RES x RES,
# SPP samples per pixel, from the central capture position and from a
# position between the grid's cameras (dx = dy = 0.01 m) that no view holds.
# Per row: the render time of each integrator (lfsim's own "rendered ... in
# X s": the slab is opened before it, once per scene) and the image's PSNR
# against what it should be: the captured view itself at the capture
# position, an exact render of the red-ball scene (path, REF_SPP) at the
# moved one, beside `lfsim lightfield render`'s PSNR at that pose.
#
#   scripts/reference/emitter_table.sh [--res N] [--spp N] [--capture-spp N] [--ref-spp N]
#                                      [--threads T] [--out DIR] [--lfsim BIN]
#
# Needs oiiotool (openimageio-tools) for the PSNR.
set -eu
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
res=1000 spp=16 capture_spp=64 ref_spp=256 threads=2 out=/tmp/lfsim_emitter_table lfsim="$root/build/apps/lfsim/lfsim"
while [ $# -gt 0 ]; do
  case "$1" in
    --res) res=$2; shift 2 ;;
    --spp) spp=$2; shift 2 ;;
    --capture-spp) capture_spp=$2; shift 2 ;;
    --ref-spp) ref_spp=$2; shift 2 ;;
    --threads) threads=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --lfsim) lfsim=$2; shift 2 ;;
    *) echo "emitter_table.sh: unknown argument '$1'; expected --res, --spp, --capture-spp, --ref-spp, --threads, --out or --lfsim" >&2; exit 2 ;;
  esac
done
case "$res$spp$capture_spp$ref_spp$threads" in *[!0-9]*) echo "emitter_table.sh: options take whole numbers" >&2; exit 2 ;; esac
command -v oiiotool >/dev/null || { echo "emitter_table.sh: needs oiiotool (apt install openimageio-tools)" >&2; exit 2; }
mkdir -p "$out"
psnr() { oiiotool "$1" "$2" --diff 2>/dev/null | awk '/Peak SNR/ {print $4; found=1} END {if (!found) print "inf"}'; }
seconds() { sed -n 's/.*rendered .* in \([0-9.]*\) s.*/\1/p' "$1" | tail -1; }
dx=0.01 dy=0.01
# The moved pose's exact image, and its camera for lightfield render.
[ -f "$out/ref_moved.png" ] || "$lfsim" render redball -D res="$res" -D spp="$ref_spp" -D integrator=path \
  -D dx=$dx -D dy=$dy -t "$threads" -o "$out/ref_moved.png" -q
f=$(awk -v r="$res" 'BEGIN {printf "%.10f", (r / 2) / (sin(25 * atan2(0, -1) / 180) / cos(25 * atan2(0, -1) / 180))}')
c=$(awk -v r="$res" 'BEGIN {printf "%.1f", r / 2 - 0.5}')
printf '{"format": "lfsim-camera", "version": 1, "camera": {"model": "opencv", "width": %s, "height": %s, "fx": %s, "fy": %s, "cx": %s, "cy": %s, "dist": [0, 0, 0, 0, 0]}, "T_world_cam": [[1, 0, 0, %s], [0, -1, 0, %s], [0, 0, -1, 2.2], [0, 0, 0, 1]]}\n' \
  "$res" "$res" "$f" "$f" "$c" "$c" "$dx" "1.01" > "$out/moved_camera.json"
echo "| views | position | direct s | path s | auto s | aov s | path nearest s | PSNR vs truth dB (quadrilinear, path) | lightfield render PSNR dB |"
echo "|---|---|---|---|---|---|---|---|---|"
for side in 1 3 5; do
  n=$((side * side))
  ds="$out/ds$side" slab="$out/redball$side.slab"
  [ -f "$ds/truth.json" ] || "$lfsim" simulate redball-grid -D side=$side -D res="$res" -D spp="$capture_spp" -o "$ds" -q
  [ -f "$slab" ] || "$lfsim" lightfield build "$ds" --poses truth -o "$slab" -q
  centre=$(ls "$ds/images" | sort | sed -n "$(( (n + 1) / 2 ))p")
  for pos in captured moved; do
    if [ $pos = captured ]; then move="-D dx=0 -D dy=0"; truth="$ds/images/$centre"; else move="-D dx=$dx -D dy=$dy"; truth="$out/ref_moved.png"; fi
    row="| $n | $pos"
    for integ in direct path auto aov; do
      ext=png; [ $integ = aov ] && ext=exr
      img="$out/v${n}_${pos}_$integ.$ext"
      # shellcheck disable=SC2086
      "$lfsim" render redball-lightfield -D slab="$slab" -D res="$res" -D spp="$spp" -D integrator=$integ $move \
        -t "$threads" -o "$img" > "$out/log" 2>&1
      row="$row | $(seconds "$out/log")"
    done
    # shellcheck disable=SC2086
    "$lfsim" render redball-lightfield -D slab="$slab" -D res="$res" -D spp="$spp" -D integrator=path -D method=nearest \
      $move -t "$threads" -o "$out/v${n}_${pos}_nearest.png" > "$out/log" 2>&1
    row="$row | $(seconds "$out/log") | $(psnr "$out/v${n}_${pos}_path.png" "$truth")"
    if [ $pos = moved ]; then
      "$lfsim" lightfield render "$slab" --camera "$out/moved_camera.json" --method quadrilinear -t "$threads" \
        -o "$out/lf${n}_moved.png" -q
      row="$row | $(psnr "$out/lf${n}_moved.png" "$truth") |"
    else
      row="$row | – |"
    fi
    echo "$row"
  done
done
