#!/usr/bin/env bash
# Motion elasticity at `--stretch 0.2` (twice the default lag) beside the
# temporal snapshot (default count) of the same model, at default settings
# otherwise, on every bundled model: whole processes, wall time, best of
# RUNS. Prints the table: model, elastic s, temporal s, ratio, and the
# elastic job's sub-steps and largest lag from its report.
#
#   benches/elastic.sh                  # best of 3, on a quiet machine
#   RUNS=1 benches/elastic.sh           # one run each
#   RESOLUTION=150 benches/elastic.sh   # a quicker, coarser table
#   BIN=path/to/futurist benches/elastic.sh   # another build (e.g. an older one)
#
# The models: each folder of tests/data with a .glb or .gltf named after it
# (the Knight's Knight.glb), the plain file, not its compressed variants.
set -euo pipefail
export LC_ALL=C
cd "$(dirname "$0")/.."

RUNS=${RUNS:-3}
BIN=${BIN:-}
if [ -z "$BIN" ]; then
    cargo build --release --quiet --bin futurist
    BIN=${CARGO_TARGET_DIR:-target}/release/futurist
fi
RES=()
[ -n "${RESOLUTION:-}" ] && RES=(--resolution "$RESOLUTION")
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT

models() {
    for dir in tests/data/*/; do
        name=$(basename "$dir")
        for f in "$dir$name.glb" "$dir$name.gltf" "$dir"Knight.glb; do
            if [ -f "$f" ]; then echo "$f"; break; fi
        done
    done
}

# Best wall time (s) of RUNS runs of `futurist sculpt MODEL ARGS...`.
best() {
    local model=$1 best="" t0 t1 s
    shift
    for _ in $(seq "$RUNS"); do
        t0=$(date +%s.%N)
        "$BIN" sculpt "$model" -o "$TMP/out.stl" --report "$TMP/report.json" -q "${RES[@]}" "$@" \
            >/dev/null 2>&1 || { echo "failed"; return; }
        t1=$(date +%s.%N)
        s=$(echo "$t1 - $t0" | bc)
        if [ -z "$best" ] || [ "$(echo "$s < $best" | bc)" = 1 ]; then best=$s; fi
    done
    printf '%.2f' "$best"
}

echo "load average: $(cut -d' ' -f1-3 /proc/loadavg), $(nproc) cores, runs: $RUNS"
echo
echo "| model | elastic s | temporal s | ratio | sub-steps | largest lag mm |"
echo "|---|---|---|---|---|---|"
for model in $(models); do
    e=$(best "$model" --technique elastic --stretch 0.2)
    facts=$(python3 -c 'import json,sys; r=json.load(open(sys.argv[1]))["report"]["elastic"]; print(r["advection_steps"], "| %.1f" % r["max_lag_mm"])' "$TMP/report.json" 2>/dev/null || echo "- | -")
    t=$(best "$model" --technique temporal)
    ratio=$( [ "$e" != failed ] && [ "$t" != failed ] && echo "scale=2; $e / $t" | bc || echo -)
    echo "| $(basename "$(dirname "$model")") | $e | $t | $ratio | $facts |"
done
