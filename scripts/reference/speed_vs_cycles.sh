#!/bin/sh
# lfsim against Blender Cycles on the same scene: render times at equal
# samples (runs alternate, A B A B ..., so that a drifting machine affects both
# alike), and the noise of each at those samples (two seeds each), so that
# time x variance compares them at equal noise as well.
#
#   scripts/reference/speed_vs_cycles.sh [--spp N] [--runs R] [--threads T] [--out DIR] [--lfsim BIN]
#
# Scene: scenes/data/cornellbox.xml (600 x 600, path). Needs Blender (3.4 was
# used) on PATH; Cycles renders it through cycles_reference.py with Cycles'
# Gaussian filter standing in for lfsim's (--allow-gaussian). Times are each
# renderer's own: lfsim's "rendered ... in X s", Cycles' render operator
# (scene sync included); process start-up is left out of both.
set -eu
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
spp=64 runs=3 threads=2 out=/tmp/lfsim_vs_cycles lfsim="$root/build/apps/lfsim/lfsim"
while [ $# -gt 0 ]; do
  case "$1" in
    --spp) spp=$2; shift 2 ;;
    --runs) runs=$2; shift 2 ;;
    --threads) threads=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --lfsim) lfsim=$2; shift 2 ;;
    *) echo "speed_vs_cycles.sh: unknown argument '$1'; expected --spp, --runs, --threads, --out or --lfsim" >&2; exit 2 ;;
  esac
done
[ -x "$lfsim" ] || { echo "speed_vs_cycles.sh: no lfsim binary at $lfsim (build first, or give --lfsim)" >&2; exit 2; }
command -v blender >/dev/null || { echo "speed_vs_cycles.sh: blender is not on PATH" >&2; exit 2; }
mkdir -p "$out"
scene="$root/scenes/data/cornellbox.xml"
cycles() { blender -b --factory-startup -t "$threads" -P "$here/cycles_reference.py" -- --scene "$scene" --threads "$threads" --out-dir "$out" "$@" 2>&1; }
median() { sort -g | awk '{v[NR] = $1} END {print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2}'; }

: > "$out/lfsim_times" && : > "$out/cycles_times"
i=1
while [ "$i" -le "$runs" ]; do
  "$lfsim" render cornellbox -D spp="$spp" -t "$threads" --seed "$i" -o "$out/lfsim_seed$i.exr" 2>&1 |
    sed -n 's/^rendered .* in \([0-9.]*\) s:.*/\1/p' >> "$out/lfsim_times"
  cycles --spp "$spp" --time-only --seed "$i" | sed -n 's/^cycles_reference: .*: \([0-9.]*\) s .*/\1/p' >> "$out/cycles_times"
  echo "run $i of $runs: lfsim $(tail -n 1 "$out/lfsim_times") s, Cycles $(tail -n 1 "$out/cycles_times") s"
  i=$((i + 1))
done
tl=$(median < "$out/lfsim_times")
tc=$(median < "$out/cycles_times")

# Noise at these samples: lfsim seeds 1 and 2 (rendered above, or now), Cycles' two halves of 2 x spp.
[ -f "$out/lfsim_seed2.exr" ] || "$lfsim" render cornellbox -D spp="$spp" -t "$threads" --seed 2 -q -o "$out/lfsim_seed2.exr"
cycles --spp $((2 * spp)) --keep-halves --allow-gaussian --name cycles > "$out/cycles_halves.log"
noise=$(blender -b --factory-startup -P "$here/noise_ratio.py" -- "$out/lfsim_seed1.exr" "$out/lfsim_seed2.exr" \
  "$out/cycles_half0.exr" "$out/cycles_half1.exr" 2>&1 | grep '^noise_ratio:')
echo "$noise"
var=$(echo "$noise" | sed -n 's/^noise_ratio: variance .*B\/A \([0-9.]*\)$/\1/p')
rel=$(echo "$noise" | sed -n 's/^noise_ratio: relative variance .*B\/A \([0-9.]*\)$/\1/p')
awk -v tl="$tl" -v tc="$tc" -v var="$var" -v rel="$rel" -v spp="$spp" -v runs="$runs" 'BEGIN {
  printf "cornellbox 600x600, %d spp, median of %d: lfsim %.2f s, Cycles %.2f s: lfsim %.2fx faster at equal samples\n", spp, runs, tl, tc, tc / tl
  printf "at equal noise (time x variance): %.2fx; at equal relative variance: %.2fx\n", tc * var / tl, tc * rel / tl
}'
