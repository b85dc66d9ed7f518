#!/usr/bin/env bash
# Two builds of futurist, timed by turns on the benchmarks' jobs as whole
# processes: for each job, PAIRS pairs run A B B A A B ..., each pair's ratio
# B/A, and their median. Run on a quiet machine (nothing else building or
# testing): the ratio of a pair cancels the host's drift, not another load.
#
#   benches/compare.sh OLD_BINARY NEW_BINARY [JOB ...]
#   PAIRS=10 (default) · OUT=DIR for the sculptures (default a temporary folder)
#
# Jobs (the benches' own): temporal (24 copies of CesiumMan at
# --resolution 400), exploded (x4 at 400), elastic (the walk at 400),
# sweep (the whole walk at 400), check (futurist check on the 24-copy STL).
# With no JOB, all five. Prints a Markdown table; exit 1 on a failed run.
set -euo pipefail
[ $# -ge 2 ] || { sed -n '2,13p' "$0"; exit 2; }
a=$(realpath "$1"); b=$(realpath "$2"); shift 2
jobs=("$@"); [ ${#jobs[@]} -gt 0 ] || jobs=(temporal exploded elastic sweep check)
pairs=${PAIRS:-10}
here=$(cd "$(dirname "$0")/.." && pwd)
model="$here/tests/data/CesiumMan/CesiumMan.glb"
out=${OUT:-$(mktemp -d)}
mkdir -p "$out"

args_of() {
  case "$1" in
    temporal) echo "sculpt $model -o $out/j.stl --count 24 --resolution 400 -q" ;;
    exploded) echo "sculpt $model -o $out/j.stl --technique exploded --copies 4 --resolution 400 -q" ;;
    elastic) echo "sculpt $model -o $out/j.stl --technique elastic --resolution 400 -q" ;;
    sweep) echo "sculpt $model -o $out/j.stl --technique sweep --resolution 400 -q" ;;
    check) echo "check $out/walk.stl -q" ;;
    *) echo "unknown job $1" >&2; exit 2 ;;
  esac
}

# Seconds of one run (wall clock), from bash's own clock.
run() {
  local bin=$1; shift
  local t0 t1
  t0=$(date +%s.%N)
  # shellcheck disable=SC2086
  "$bin" $* >/dev/null || { echo "failed: $bin $*" >&2; exit 1; }
  t1=$(date +%s.%N)
  awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.4f\n", b - a }'
}

median() { sort -g | awk '{v[NR]=$1} END {print (NR%2 ? v[(NR+1)/2] : (v[NR/2]+v[NR/2+1])/2)}'; }

for j in "${jobs[@]}"; do
  [ "$j" != check ] || [ -f "$out/walk.stl" ] ||
    "$a" sculpt "$model" -o "$out/walk.stl" --count 24 --resolution 400 -q
done

echo "| job | A median (s) | B median (s) | B/A, median of $pairs pairs | pairs' range |"
echo "|---|---|---|---|---|"
for j in "${jobs[@]}"; do
  args=$(args_of "$j")
  run "$a" "$args" >/dev/null # warm the page cache
  ta=(); tb=(); r=()
  for ((k = 0; k < pairs; k++)); do
    if ((k % 2 == 0)); then x=$(run "$a" "$args"); y=$(run "$b" "$args")
    else y=$(run "$b" "$args"); x=$(run "$a" "$args"); fi
    ta+=("$x"); tb+=("$y"); r+=("$(awk -v x="$x" -v y="$y" 'BEGIN { printf "%.4f\n", y / x }')")
  done
  ma=$(printf '%s\n' "${ta[@]}" | median); mb=$(printf '%s\n' "${tb[@]}" | median)
  mr=$(printf '%s\n' "${r[@]}" | median)
  lo=$(printf '%s\n' "${r[@]}" | sort -g | head -1); hi=$(printf '%s\n' "${r[@]}" | sort -g | tail -1)
  printf '| %s | %.3f | %.3f | %.3f | %.3f-%.3f |\n' "$j" "$ma" "$mb" "$mr" "$lo" "$hi"
done
