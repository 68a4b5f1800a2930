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
case "$spp$runs$threads" in *[!0-9]*) echo "speed_vs_cycles.sh: --spp, --runs and --threads take whole numbers" >&2; exit 2 ;; esac
[ "$spp" -ge 1 ] && [ "$runs" -ge 1 ] && [ "$threads" -ge 1 ] ||
  { echo "speed_vs_cycles.sh: --spp, --runs and --threads must be at least 1" >&2; exit 2; }
[ -x "$lfsim" ] || { echo "speed_vs_cycles.sh: no lfsim binary at $lfsim (build first, or give --lfsim)" >&2; exit 2; }
command -v blender >/dev/null || { echo "speed_vs_cycles.sh: blender is not on PATH" >&2; exit 2; }
mkdir -p "$out"
scene="$root/scenes/data/cornellbox.xml"
# Each helper logs to a file and prints only the figure asked for; a failed
# render or a missing figure stops the script with the log's name.
cycles() {
  blender -b --factory-startup --python-exit-code 1 -t "$threads" -P "$here/cycles_reference.py" -- \
    --scene "$scene" --threads "$threads" --out-dir "$out" "$@"
}
fail() { echo "speed_vs_cycles.sh: $1; see $2" >&2; exit 1; }
lfsim_time() {  # seed, output image
  "$lfsim" render cornellbox -D spp="$spp" -t "$threads" --seed "$1" -o "$2" > "$out/lfsim.log" 2>&1 ||
    fail "lfsim failed" "$out/lfsim.log"
  t=$(sed -n 's/^rendered .* in \([0-9.]*\) s:.*/\1/p' "$out/lfsim.log")
  [ -n "$t" ] || fail "lfsim printed no render time" "$out/lfsim.log"
  echo "$t"
}
cycles_time() {  # seed
  cycles --spp "$spp" --time-only --seed "$1" > "$out/cycles.log" 2>&1 || fail "Cycles failed" "$out/cycles.log"
  t=$(sed -n 's/^cycles_reference: .*: \([0-9.]*\) s .*/\1/p' "$out/cycles.log")
  [ -n "$t" ] || fail "Cycles printed no render time" "$out/cycles.log"
  echo "$t"
}
median() { sort -g | awk '{v[NR] = $1} END {print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2}'; }

: > "$out/lfsim_times" && : > "$out/cycles_times"
i=1
while [ "$i" -le "$runs" ]; do
  tl=$(lfsim_time "$i" "$out/lfsim_seed$i.exr")
  tc=$(cycles_time "$i")
  echo "$tl" >> "$out/lfsim_times"
  echo "$tc" >> "$out/cycles_times"
  echo "run $i of $runs: lfsim $tl s, Cycles $tc s"
  i=$((i + 1))
done
tl=$(median < "$out/lfsim_times")
tc=$(median < "$out/cycles_times")

# Noise at these samples: lfsim seeds 1 and 2 (rendered above, or now), Cycles' two halves of 2 x spp.
[ "$runs" -ge 2 ] || lfsim_time 2 "$out/lfsim_seed2.exr" > /dev/null
cycles --spp $((2 * spp)) --keep-halves --allow-gaussian --name cycles > "$out/cycles_halves.log" 2>&1 ||
  fail "Cycles failed" "$out/cycles_halves.log"
blender -b --factory-startup --python-exit-code 1 -P "$here/noise_ratio.py" -- "$out/lfsim_seed1.exr" \
  "$out/lfsim_seed2.exr" "$out/cycles_half0.exr" "$out/cycles_half1.exr" > "$out/noise.log" 2>&1 ||
  fail "noise_ratio.py failed" "$out/noise.log"
noise=$(grep '^noise_ratio:' "$out/noise.log") || fail "noise_ratio.py printed nothing" "$out/noise.log"
echo "$noise"
var=$(echo "$noise" | sed -n 's/^noise_ratio: variance .*B\/A \([0-9.]*\)$/\1/p')
rel=$(echo "$noise" | sed -n 's/^noise_ratio: relative variance .*B\/A \([0-9.]*\)$/\1/p')
awk -v tl="$tl" -v tc="$tc" -v var="$var" -v rel="$rel" -v spp="$spp" -v runs="$runs" 'BEGIN {
  printf "cornellbox 600x600, %d spp, median of %d: lfsim %.2f s, Cycles %.2f s: lfsim %.2fx faster at equal samples\n", spp, runs, tl, tc, tc / tl
  printf "at equal noise (time x variance): %.2fx; at equal relative variance: %.2fx\n", tc * var / tl, tc * rel / tl
}'
